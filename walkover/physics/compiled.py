"""CasADi functions compiled to C and called through ctypes, for the controller's hot loop.

A CasADi call from Python costs ~20 us, more than the physics step. The same expression graph is
generated as C, compiled once into a cache folder keyed by its hash, and called with preallocated
buffers (~1 us). Without a C compiler the CasADi function itself is used: same numbers, slower.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile

import casadi as ca

from walkover.common.cache import cache_dir


def _flat(f: ca.Function) -> ca.Function:
    """One dense input vector, one dense output vector."""
    ins = [ca.SX.sym(f"i{k}", f.sparsity_in(k)) for k in range(f.n_in())]
    outs = f(*ins)
    outs = outs if isinstance(outs, (list, tuple)) else [outs]
    flat_in = ca.vertcat(*[ca.vec(x) for x in ins])
    return ca.Function(f.name() + "_flat", [flat_in], [ca.vertcat(*[ca.vec(ca.densify(y)) for y in outs])])


def build_library(name: str, functions: list[ca.Function], extra_source: str = "", include: tuple = (),
                  key_extra: str = "", link: tuple = ()) -> ctypes.CDLL | None:
    """Generate C for `functions` (plus `extra_source`), compile once into the cache folder (common.cache) keyed
    by content, load it. With the cache off, it is compiled for this process only.

    None when there is no C compiler or the build fails: callers then use the CasADi functions.
    """
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return None
    digest = "".join(f.serialize() for f in functions) + extra_source + key_extra + ca.__version__ + "".join(link)
    folder = cache_dir()
    with tempfile.TemporaryDirectory() as tmp:  # a library loaded from it stays mapped once it is removed
        key = hashlib.sha256(digest.encode()).hexdigest()[:16]
        path = os.path.join(tmp if folder is None else folder, f"{name}-{key}.so")
        if not os.path.exists(path):
            try:
                os.makedirs(os.path.dirname(path), exist_ok=True)
                gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
                for f in functions:
                    gen.add(f)
                gen.generate(tmp + os.sep)
                src = os.path.join(tmp, f"{name}.c")
                with open(src, "a") as fh:
                    fh.write(extra_source)
                out = os.path.join(tmp, f"{name}.build.so")
                flags = [x for d in include for x in ("-I", d)]
                subprocess.run([cc, "-O2", "-shared", "-fPIC", *flags, src, "-o", out, *link, "-lm"], check=True,
                               capture_output=True)
                os.replace(out, path)  # atomic: concurrent processes never load a half-written library
            except (subprocess.CalledProcessError, OSError):
                return None
        return ctypes.CDLL(path)


class Compiled:
    """Call `f` with one flat list of inputs; returns one flat list of outputs."""

    def __init__(self, f: ca.Function):
        self.f = _flat(f)
        self.n_in, self.n_out = self.f.nnz_in(0), self.f.nnz_out(0)
        so = build_library(self.f.name(), [self.f])
        self.native = so is not None
        if so is None:
            self._call = lambda x: list(self.f(x).nonzeros())
        else:
            self._bind(so)

    def _bind(self, so) -> None:
        name = self.f.name()
        fn = getattr(so, name)
        work = getattr(so, name + "_work")
        sz = [ctypes.c_longlong() for _ in range(4)]
        work(*[ctypes.byref(s) for s in sz])
        n_arg, n_res, n_iw, n_w = (max(int(s.value), 1) for s in sz)
        self._x = (ctypes.c_double * self.n_in)()
        self._y = (ctypes.c_double * self.n_out)()
        self._arg = (ctypes.POINTER(ctypes.c_double) * n_arg)()
        self._res = (ctypes.POINTER(ctypes.c_double) * n_res)()
        self._arg[0] = ctypes.cast(self._x, ctypes.POINTER(ctypes.c_double))
        self._res[0] = ctypes.cast(self._y, ctypes.POINTER(ctypes.c_double))
        self._iw = (ctypes.c_longlong * n_iw)()
        self._w = (ctypes.c_double * n_w)()
        fn.restype = ctypes.c_int
        self._fn, self._so = fn, so
        x, y, arg, res, iw, w = self._x, self._y, self._arg, self._res, self._iw, self._w

        def call(values):
            x[:] = values
            fn(arg, res, iw, w, 0)
            return y[:]

        self._call = call

    def __call__(self, values) -> list[float]:
        return self._call(values)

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

CACHE = os.environ.get("WALKOVER_CACHE", os.path.join(os.path.expanduser("~"), ".cache", "walkover"))


def _flat(f: ca.Function) -> ca.Function:
    """One dense input vector, one dense output vector."""
    ins = [ca.SX.sym(f"i{k}", f.sparsity_in(k)) for k in range(f.n_in())]
    outs = f(*ins)
    outs = outs if isinstance(outs, (list, tuple)) else [outs]
    flat_in = ca.vertcat(*[ca.vec(x) for x in ins])
    return ca.Function(f.name() + "_flat", [flat_in], [ca.vertcat(*[ca.vec(ca.densify(y)) for y in outs])])


class Compiled:
    """Call `f` with one flat list of inputs; returns one flat list of outputs."""

    def __init__(self, f: ca.Function):
        self.f = _flat(f)
        self.n_in, self.n_out = self.f.nnz_in(0), self.f.nnz_out(0)
        self.native = False
        try:
            self._load()
            self.native = True
        except (OSError, subprocess.CalledProcessError, FileNotFoundError):
            self._call = lambda x: list(self.f(x).nonzeros())

    def _load(self) -> None:
        cc = shutil.which("cc") or shutil.which("gcc")
        if cc is None:
            raise FileNotFoundError("no C compiler")
        name = self.f.name()
        key = hashlib.sha256((self.f.serialize() + ca.__version__).encode()).hexdigest()[:16]
        os.makedirs(CACHE, exist_ok=True)
        lib = os.path.join(CACHE, f"{name}-{key}.so")
        if not os.path.exists(lib):
            with tempfile.TemporaryDirectory() as tmp:
                cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
                cg.add(self.f)
                cg.generate(tmp + os.sep)
                out = os.path.join(tmp, "f.so")
                subprocess.run([cc, "-O2", "-shared", "-fPIC", os.path.join(tmp, f"{name}.c"), "-o", out],
                               check=True, capture_output=True)
                os.replace(out, lib)  # atomic: concurrent processes never load a half-written library
        so = ctypes.CDLL(lib)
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

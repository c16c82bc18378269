"""CasADi functions compiled to C and called through ctypes: the controller's hot loop, and grids of points.

A CasADi call from Python costs ~20 us, more than the physics step. The same expression graph is
generated as C, compiled once into a cache folder keyed by its hash, and called with preallocated
buffers (~1 us); `Batched` evaluates it at many points in one call. Without a C compiler the CasADi
function itself is used: same numbers, slower.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile

import casadi as ca
import numpy as np

from walkover.common.cache import cache_dir, mark_used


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
        else:
            mark_used(path)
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


BATCH_C = """
int {name}_batch(const double* x, double* y, long n) {{
  const double* arg[{n_arg}];
  double* res[{n_res}];
  casadi_int iw[{n_iw}];
  double w[{n_w}];
  for (long k = 0; k < n; k++) {{
    arg[0] = x + {n_in} * k;
    res[0] = y + {n_out} * k;
    if ({name}(arg, res, iw, w, 0)) return 1;
  }}
  return 0;
}}
"""


def column(values) -> np.ndarray:
    """One input of a Batched call that holds for every point: a (k, 1) column."""
    return np.reshape(np.asarray(values, float), (-1, 1))


class Batched:
    """`f` at many points in one call: inputs as the columns of a (n_in, n) array (CasADi's own layout for
    f.map(n)), outputs likewise (n_out, n). Native when a C compiler is present, else f.map(n): same numbers."""

    def __init__(self, f: ca.Function):
        self.f = _flat(f)
        self.n_in, self.n_out = self.f.nnz_in(0), self.f.nnz_out(0)
        self._rows = np.cumsum([f.numel_out(k) for k in range(f.n_out())])[:-1]  # where each output's rows end
        name = self.f.name()
        sizes = {"n_arg": max(self.f.sz_arg(), 1), "n_res": max(self.f.sz_res(), 1), "n_iw": max(self.f.sz_iw(), 1),
                 "n_w": max(self.f.sz_w(), 1)}
        so = build_library(name + "_batch", [self.f], BATCH_C.format(name=name, n_in=self.n_in, n_out=self.n_out,
                                                                        **sizes))
        self.native = so is not None
        if so is not None:
            self._fn = getattr(so, name + "_batch")
            self._fn.restype = ctypes.c_int
            self._fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long]
            self._so = so

    def __call__(self, *inputs) -> np.ndarray:
        """f at n points, its inputs in f's order: each a (k, n) array, a (k, 1) column or a scalar that holds for
        every point, or an (n,) row of one-number inputs."""
        rows = [np.asarray(c, float).reshape(1, -1) if np.ndim(c) < 2 else np.asarray(c, float) for c in inputs]
        n = max(r.shape[1] for r in rows)
        x = np.vstack([np.broadcast_to(r, (r.shape[0], n)) for r in rows])
        if x.shape[0] != self.n_in:
            raise ValueError(f"{self.f.name()}: {x.shape[0]} inputs per point, it takes {self.n_in}")
        if not self.native:
            return np.array(self.f.map(n)(x))
        xt = np.ascontiguousarray(x.T)
        y = np.empty((n, self.n_out))
        if self._fn(xt.ctypes.data, y.ctypes.data, n):
            raise ArithmeticError(f"{self.f.name()} failed at one of {n} points")
        return y.T

    def outputs(self, *inputs) -> list[np.ndarray]:
        """As calling it, split into f's outputs: each a (k, n) array of its k numbers at the n points."""
        return np.split(self(*inputs), self._rows)

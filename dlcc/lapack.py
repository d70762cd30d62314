"""LAPACK's real eigen-decomposition (``dgeev``) for compiled kernels, with its complex eigenvalues kept.

numba's ``np.linalg.eig`` on a real matrix calls ``dgeev`` but refuses a result with complex eigenvalues (NumPy
below 2.5 returned a real array there), so a real matrix with complex eigenvalues must be decomposed in complex
arithmetic (``zgeev``): 2.3 times the time at 12 states (97–102 µs against 37–44 µs with the inverse, ad hoc,
numba 0.68) and eigenvectors of a conjugate pair conjugate only to rounding. :func:`real_eigenvectors` calls
``dgeev`` itself, through the address SciPy exports for Cython (``scipy.linalg.cython_lapack``), registered with
LLVM under a name of its own so that kernels that call it can still be cached: the cached code refers to the name,
which every process binds again when it imports this module.
"""

from __future__ import annotations

import llvmlite.binding as llvm
import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.extending import get_cython_function_address, intrinsic

_DGEEV_SYMBOL = "dlcc_lapack_dgeev"
llvm.add_symbol(_DGEEV_SYMBOL, get_cython_function_address("scipy.linalg.cython_lapack", "dgeev"))


@intrinsic
def _dgeev_right(typingctx, a, wr, wi, vl, vr, work, info):
    """``dgeev('N', 'V', n, a, n, wr, wi, vl, 1, vr, n, work, lwork, info)``: n from ``a``'s first dimension, lwork
    from ``work``'s length; every argument a C-contiguous array (``a``, ``vr`` (n, n) read as Fortran order, ``info``
    int32 (1,))."""
    f64 = types.Array(types.float64, 1, "C")
    if not (a == vr == types.Array(types.float64, 2, "C") and wr == wi == vl == work == f64
            and info == types.Array(types.int32, 1, "C")):
        raise TypingError("_dgeev_right takes C-contiguous float64 arrays a, vr (2-d) and wr, wi, vl, work (1-d), "
                          "and an int32 (1,) info")
    sig = types.void(a, wr, wi, vl, vr, work, info)

    def codegen(context, builder, signature, args):
        arrays = [context.make_array(t)(context, builder, v) for t, v in zip(signature.args, args)]
        a_, wr_, wi_, vl_, vr_, work_, info_ = arrays
        i8, i32 = ir.IntType(8), ir.IntType(32)

        def by_reference(value):  # Fortran takes every scalar by reference
            ptr = cgutils.alloca_once(builder, value.type)
            builder.store(value, ptr)
            return ptr

        n = by_reference(builder.trunc(cgutils.unpack_tuple(builder, a_.shape)[0], i32))
        lwork = by_reference(builder.trunc(cgutils.unpack_tuple(builder, work_.shape)[0], i32))
        one = by_reference(ir.Constant(i32, 1))
        no, yes = by_reference(ir.Constant(i8, ord("N"))), by_reference(ir.Constant(i8, ord("V")))
        f64p, i8p, i32p = ir.DoubleType().as_pointer(), i8.as_pointer(), i32.as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i8p, i32p, f64p, i32p, f64p, f64p, f64p, i32p, f64p, i32p,
                                               f64p, i32p, i32p])
        fn = cgutils.get_or_insert_function(builder.module, fnty, _DGEEV_SYMBOL)
        builder.call(fn, [no, yes, n, a_.data, n, wr_.data, wi_.data, vl_.data, one, vr_.data, n, work_.data,
                          lwork, info_.data])
        return context.get_dummy_value()

    return sig, codegen


@njit(cache=True, error_model="numpy")
def real_eigenvectors(a):
    """Eigenvalues and right eigenvectors of a real square matrix, in LAPACK's real form.

    Parameters
    ----------
    a : ndarray, shape (n, n), float64
        The matrix (not modified).

    Returns
    -------
    wr, wi : ndarray, shape (n,)
        Real and imaginary parts of the eigenvalues. A complex-conjugate pair is consecutive, the one with positive
        imaginary part first.
    basis : ndarray, shape (n, n)
        Columns: for a real eigenvalue j its eigenvector; for a pair j, j + 1 the real and imaginary parts a, b of
        the first one's eigenvector, so that its eigenvectors are a ± i b exactly. Each eigenvector has unit
        Euclidean norm and its largest component real.

    Raises
    ------
    numpy.linalg.LinAlgError
        Where ``a`` is not square or not finite, or the QR algorithm does not converge.
    """
    n = a.shape[0]
    if a.shape[1] != n:
        raise np.linalg.LinAlgError("Last 2 dimensions of the array must be square.")
    if n == 0:  # LAPACK rejects N = 0 with LDA = 0
        return np.empty(0), np.empty(0), np.empty((0, 0))
    for i in range(n):
        for j in range(n):
            if not np.isfinite(a[i, j]):
                raise np.linalg.LinAlgError("Array must not contain infs or NaNs.")
    fortran = a.T.copy()  # C order of aᵀ is Fortran order of a; dgeev overwrites it
    wr, wi = np.empty(n), np.empty(n)
    vl, vr = np.empty(1), np.empty((n, n))
    work = np.empty(8 * n)  # dgeev needs 4n with right eigenvectors
    info = np.zeros(1, np.int32)
    _dgeev_right(fortran, wr, wi, vl, vr, work, info)
    if info[0] > 0:
        raise np.linalg.LinAlgError("Eigenvalues did not converge.")
    if info[0] < 0:
        raise np.linalg.LinAlgError("LAPACK's dgeev rejected one of its arguments.")
    return wr, wi, vr.T.copy()  # vr holds the columns in Fortran order

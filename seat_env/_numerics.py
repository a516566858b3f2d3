"""Elementary functions written so that numba loops over envs vectorise.

A loop over envs vectorises only if its body is straight-line code without calls LLVM cannot
widen; ``math.sin``/``math.cos`` are libm calls, so the kernels use :func:`sincos` instead.
"""

from __future__ import annotations

import math

from llvmlite import ir
from numba import types
from numba.extending import intrinsic
from ._jit import kernel

__all__ = ["fma", "sincos"]


@intrinsic
def fma(typingctx, a, b, c):
    """``a·b + c`` rounded once (LLVM's ``llvm.fma``): one instruction on CPUs with FMA, and
    it vectorises. Used explicitly, not by letting LLVM contract (``fastmath``): contraction
    may differ between a loop's vector body and its scalar remainder, and the kernels promise
    that an env's result does not depend on its position in the batch.
    """
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        f64 = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [f64, f64, f64])
        return builder.call(fn, [context.cast(builder, v, t, types.float64)
                                 for v, t in zip(args, signature.args)])

    return sig, codegen

_TWO_OVER_PI = 2.0 / math.pi
# pi/2 = _PIO2_1 + _PIO2_1T: the first 33 bits of pi/2 and the rest (fdlibm, e_rem_pio2.c);
# k * _PIO2_1 is exact for |k| < 2**20, so the reduction is accurate for |x| < 1.6e6 rad.
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_1T = 6.07710050650619224932e-11
# Minimax polynomials on [-pi/4, pi/4] (fdlibm k_sin.c / k_cos.c, Sun Microsystems 1993;
# |error| < 2**-58 relative to the polynomial's range).
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@kernel(python=True, inline="always", error_model="numpy")
def sincos(x):
    """``(sin x, cos x)`` without a branch or a libm call.

    ``x = kπ/2 + r`` with ``|r| ≤ π/4`` (Cody-Waite reduction with fdlibm's two-part π/2), the
    fdlibm minimax kernels for sin and cos of ``r`` (Horner steps as :func:`fma`), then the
    quadrant ``k mod 4`` chosen by selects. Agrees with libm within 2 ulp (absolute 4.5e-16) for ``|x| < 1e6`` rad
    (``tests/test_dynamics.py``); beyond that the reduction loses accuracy.
    """
    k = math.floor(fma(x, _TWO_OVER_PI, 0.5))
    r = fma(-k, _PIO2_1T, fma(-k, _PIO2_1, x))
    z = r * r
    sp = fma(r * z, fma(z, fma(z, fma(z, fma(z, fma(z, _S6, _S5), _S4), _S3), _S2), _S1), r)
    cp = fma(z * z, fma(z, fma(z, fma(z, fma(z, fma(z, _C6, _C5), _C4), _C3), _C2), _C1), fma(-0.5, z, 1.0))
    q = k - 4.0 * math.floor(k * 0.25)
    sn = sp if q == 0.0 else (cp if q == 1.0 else (-sp if q == 2.0 else -cp))
    cs = cp if q == 0.0 else (-sp if q == 1.0 else (-cp if q == 2.0 else sp))
    return sn, cs

"""Arithmetic whose results are the same bits on every x86-64 processor, for the generators.

Why: the sample bags must be the same bytes wherever they are made, and three libraries
under numpy pick their code by the processor, each rounding differently:

- numpy's SIMD-dispatched ufuncs (np.sin, np.cos, np.exp, np.log, np.power, np.arctan2 ...
  in float32 and float64 have AVX2/AVX-512 versions; NPY_DISABLE_CPU_FEATURES switches them);
- glibc's libm (math.sin, math.cos, math.atan, math.atan2, math.exp, math.log, and through
  log numpy's legacy RandomState.standard_normal) has FMA variants chosen at load time
  (GLIBC_TUNABLES=glibc.cpu.hwcaps=-FMA,-AVX2 switches them);
- OpenBLAS (every float64 `@`, np.dot, np.linalg.norm of a vector) picks its kernels by the
  processor (OPENBLAS_CORETYPE switches them); its FMA kernels round differently.

What is portable: IEEE-754 + - * / and sqrt, comparisons, floor/rint, frexp/ldexp are
exactly rounded, so a function built from them alone gives the same bits whatever the SIMD
width, as long as the order of the operations is fixed. Everything here is built so:
sin/cos/exp/log/atan by range reduction and a Taylor polynomial evaluated by Horner's rule
(errors ~1e-16, far below what the sim needs; test_portable checks them against numpy),
products of small matrices as a fixed sequence of elementwise multiply-adds, and normal
deviates by Box-Muller from RandomState's uniforms (which are integer arithmetic).
Each function takes a Python float (pure Python, fast in the route's loops) or an array.
"""

import math

import numpy as np

# Cody-Waite split of pi/2 (fdlibm's e_rem_pio2.c): PIO2_1 has 33 significant bits, so
# n * PIO2_1 is exact for |n| < 2**20 (|x| < 1.6e6 rad, far beyond any argument here).
PIO2_1 = float.fromhex('0x1.921fb544p+0')
PIO2_2 = float.fromhex('0x1.0b4611a6p-34')
PIO2_3 = float.fromhex('0x1.3198a2e037073p-69')
TWO_OVER_PI = 2.0 / math.pi
LN2_HI = float.fromhex('0x1.62e42feep-1')
LN2_LO = float.fromhex('0x1.a39ef35793c76p-33')
INV_LN2 = 1.0 / math.log(2.0)   # only rounds the reduction's n: any value near 1/ln 2 works
SQRT_HALF = math.sqrt(0.5)
PI = math.pi
PI_2 = math.pi / 2.0
PI_4 = math.pi / 4.0

# Taylor coefficients, from exact factorials (Python's int -> float is correctly rounded)
_SIN = tuple((-1.0) ** i / math.factorial(2 * i + 1) for i in range(1, 10))   # z^1 .. z^9
_COS = tuple((-1.0) ** i / math.factorial(2 * i) for i in range(1, 11))       # z^1 .. z^10
_EXP = tuple(1.0 / math.factorial(i) for i in range(15))                       # r^0 .. r^14
_LOG = tuple(1.0 / (2 * i + 1) for i in range(13))                             # s^0 .. s^24 (even)
_ATAN = tuple((-1.0) ** i / (2 * i + 1) for i in range(14))                    # v^0 .. v^26 (even)


def _horner(coefs, z):
    acc = coefs[-1]
    for c in coefs[-2::-1]:
        acc = acc * z + c
    return acc


def _is_scalar(x):
    return isinstance(x, (float, int)) or (np.ndim(x) == 0 and not isinstance(x, np.ndarray))


# --------------------------------------------------------------------------- sin, cos

def _reduce_pio2(x, n):
    return ((x - n * PIO2_1) - n * PIO2_2) - n * PIO2_3


def _kernels(r):
    z = r * r
    return r + r * z * _horner(_SIN, z), 1.0 + z * _horner(_COS, z)


def _sincos_float(x):
    """sincos of a Python float: the same operations as the array path, unrolled (the
    route's loops call it a few hundred thousand times)."""
    n = math.floor(x * TWO_OVER_PI + 0.5)
    f = float(n)
    r = ((x - f * PIO2_1) - f * PIO2_2) - f * PIO2_3
    z = r * r
    s1, s2, s3, s4, s5, s6, s7, s8, s9 = _SIN
    c1, c2, c3, c4, c5, c6, c7, c8, c9, c10 = _COS
    s = r + r * z * (((((((((s9 * z + s8) * z + s7) * z + s6) * z + s5) * z + s4) * z + s3)
                         * z + s2) * z + s1))
    c = 1.0 + z * ((((((((((c10 * z + c9) * z + c8) * z + c7) * z + c6) * z + c5) * z + c4)
                         * z + c3) * z + c2) * z + c1))
    q = n & 3
    return ((s, c), (c, -s), (-s, -c), (-c, s))[q]


def sincos(x):
    """(sin x, cos x), x in radians."""
    if type(x) is float:            # noqa: E721  (the fast path; np.float64 goes below)
        return _sincos_float(x)
    if _is_scalar(x):
        return _sincos_float(float(x))
    x = np.asarray(x, dtype=float)
    n = np.floor(x * TWO_OVER_PI + 0.5)
    s, c = _kernels(_reduce_pio2(x, n))
    q = n.astype(np.int64) & 3
    sin = np.where(q == 0, s, np.where(q == 1, c, np.where(q == 2, -s, -c)))
    cos = np.where(q == 0, c, np.where(q == 1, -s, np.where(q == 2, -c, s)))
    return sin, cos


# float32 sin and cos of float64 arguments, for the caster's inner loop (errors ~2e-7):
# reduced modulo pi in float64 (r in [-pi/2, pi/2], sign (-1)^n), polynomials in float32,
# in place to keep it within about twice numpy's own SIMD float32 sin and cos.
PI_A = float.fromhex('0x1.921fb544p+1')
PI_B = float.fromhex('0x1.0b4611a626331p-33')
_SIN32 = tuple(np.float32(c) for c in _SIN[:6])
_COS32 = tuple(np.float32(c) for c in _COS[:7])


def _horner_1(coefs, z):
    """1 + z * (c0 + z * (c1 + ...)), in place."""
    acc = z * coefs[-1]
    for c in coefs[-2::-1]:
        acc += c
        acc *= z
    acc += np.float32(1.0)
    return acc


def sincos32(x):
    """(sin x, cos x) as float32 arrays, x a float64 array (radians)."""
    x = np.asarray(x, dtype=float)
    n = x * (1.0 / PI)
    n += 0.5
    np.floor(n, out=n)
    r = n * PI_A
    np.subtract(x, r, out=r)
    r -= n * PI_B
    r = r.astype(np.float32)
    sign = (n.astype(np.int64) & 1).astype(np.float32)
    sign *= np.float32(-2.0)
    sign += np.float32(1.0)
    z = r * r
    s = _horner_1(_SIN32, z)
    s *= r
    s *= sign
    c = _horner_1(_COS32, z)
    c *= sign
    return s, c


def sin(x):
    return sincos(x)[0]


def cos(x):
    return sincos(x)[1]


# --------------------------------------------------------------------------- exp, log, power

def exp(x):
    if _is_scalar(x):
        x = float(x)
        n = float(math.floor(x * INV_LN2 + 0.5))
        r = (x - n * LN2_HI) - n * LN2_LO
        return math.ldexp(_horner(_EXP, r), int(n))
    x = np.asarray(x, dtype=float)
    n = np.floor(x * INV_LN2 + 0.5)
    r = (x - n * LN2_HI) - n * LN2_LO
    return np.ldexp(_horner(_EXP, r), n.astype(np.int64))


def log(x):
    """Natural logarithm of x > 0."""
    if _is_scalar(x):
        m, k = math.frexp(float(x))
        if m < SQRT_HALF:
            m, k = m * 2.0, k - 1
        s = (m - 1.0) / (m + 1.0)
        return k * LN2_HI + (k * LN2_LO + 2.0 * s * _horner(_LOG, s * s))
    m, k = np.frexp(np.asarray(x, dtype=float))
    low = m < SQRT_HALF
    m = np.where(low, m * 2.0, m)
    k = (k - low).astype(float)
    s = (m - 1.0) / (m + 1.0)
    return k * LN2_HI + (k * LN2_LO + 2.0 * s * _horner(_LOG, s * s))


def power(x, p):
    """x ** p for x > 0."""
    return exp(p * log(x))


# --------------------------------------------------------------------------- atan, atan2

def _atan_01(t):
    """atan on [0, 1]: to [-tan(pi/8), tan(pi/8)] about pi/4, then one half-angle step
    (atan u = 2 atan(u / (1 + sqrt(1 + u^2)))) to |v| <= 0.2."""
    if _is_scalar(t):
        big = t > 0.41421356237309503
        u = (t - 1.0) / (t + 1.0) if big else t
        v = u / (1.0 + math.sqrt(1.0 + u * u))
        a = 2.0 * v * _horner(_ATAN, v * v)
        return PI_4 + a if big else a
    big = t > 0.41421356237309503
    u = np.where(big, (t - 1.0) / (t + 1.0), t)
    v = u / (1.0 + np.sqrt(1.0 + u * u))
    a = 2.0 * v * _horner(_ATAN, v * v)
    return np.where(big, PI_4 + a, a)


def atan(x):
    if _is_scalar(x):
        x = float(x)
        ax = abs(x)
        a = PI_2 - _atan_01(1.0 / ax) if ax > 1.0 else _atan_01(ax)
        return -a if x < 0.0 else a
    x = np.asarray(x, dtype=float)
    ax = np.abs(x)
    with np.errstate(divide='ignore'):
        a = np.where(ax > 1.0, PI_2 - _atan_01(1.0 / np.maximum(ax, 1.0)), _atan_01(np.minimum(ax, 1.0)))
    return np.where(x < 0.0, -a, a)


def atan2(y, x):
    """The angle of (x, y) in (-pi, pi], as math.atan2 (atan2(0, 0) = 0)."""
    if _is_scalar(y) and _is_scalar(x):
        y, x = float(y), float(x)
        if x == 0.0:
            return 0.0 if y == 0.0 else (PI_2 if y > 0.0 else -PI_2)
        ay, ax = abs(y), abs(x)
        a = _atan_01(ay / ax) if ay <= ax else PI_2 - _atan_01(ax / ay)
        if x < 0.0:
            a = PI - a
        return -a if y < 0.0 else a
    y, x = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(x, dtype=float))
    ay, ax = np.abs(y), np.abs(x)
    with np.errstate(divide='ignore', invalid='ignore'):
        small = ay <= ax
        a = np.where(small, _atan_01(np.where(small, ay / np.where(ax == 0.0, 1.0, ax), 0.0)),
                     PI_2 - _atan_01(np.where(small, 0.0, ax / np.where(ay == 0.0, 1.0, ay))))
    a = np.where(ax + ay == 0.0, 0.0, a)
    a = np.where(x < 0.0, PI - a, a)
    return np.where(y < 0.0, -a, a)


def hypot(x, y):
    if _is_scalar(x) and _is_scalar(y):
        return math.sqrt(x * x + y * y)
    return np.sqrt(np.asarray(x) * x + np.asarray(y) * y)


# --------------------------------------------------------------------------- linear algebra

def matmul(A, B):
    """A @ B, each output element summed over k in order 0, 1, ..., (no BLAS): for the
    small matrices of poses and the (N x 3) @ (3 x M) products of the caster. A is
    (..., n, k) or (k,), B is (..., k, m) or (k,), as numpy's matmul; float32 stays
    float32, anything else is float64."""
    A, B = np.asarray(A), np.asarray(B)
    dtype = np.result_type(A, B, np.float32)
    A, B = A.astype(dtype, copy=False), B.astype(dtype, copy=False)
    a1, b1 = A.ndim == 1, B.ndim == 1
    A2 = A[None, :] if a1 else A
    B2 = B[:, None] if b1 else B
    k = A2.shape[-1]
    if k <= 4 and A2.ndim == 2 and B2.ndim == 2:
        # poses: one product array, summed over k by add.reduce, which adds fewer than
        # 8 terms one after the other in index order (numpy's pairwise sum starts at 8)
        out = (A2[:, :, None] * B2[None, :, :]).sum(axis=1)
    else:
        out = A2[..., :, 0:1] * B2[..., 0:1, :]
        for j in range(1, k):
            out = out + A2[..., :, j:j + 1] * B2[..., j:j + 1, :]
    if b1:
        out = out[..., 0]
    if a1:
        out = out[..., 0, :] if not b1 else out[..., 0]
    return out


def mul(*matrices):
    """A @ B @ C ... left to right, by `matmul`."""
    out = matrices[0]
    for M in matrices[1:]:
        out = matmul(out, M)
    return out


def dot(a, b):
    """Sum of a[i] * b[i] over the last axis, in order."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    out = a[..., 0] * b[..., 0]
    for j in range(1, max(a.shape[-1], b.shape[-1])):
        out = out + a[..., j] * b[..., j]
    return out


def norm(v, axis=None):
    """Euclidean norm of a vector (axis None: all of it, in order) or along the last axis."""
    v = np.asarray(v, dtype=float)
    if axis is None:
        return float(math.sqrt(float(dot(v.ravel(), v.ravel()))))
    if axis not in (-1, v.ndim - 1):
        raise ValueError('portable.norm: only the last axis')
    return np.sqrt(dot(v, v))


# --------------------------------------------------------------------------- random

def standard_normal(rng, size=None):
    """N(0, 1) deviates from a numpy RandomState by Box-Muller on its uniforms (legacy
    standard_normal goes through libm's log, which differs by processor): two uniforms per
    deviate, so the stream's use is fixed by `size`."""
    shape = () if size is None else (size,) if isinstance(size, int) else tuple(size)
    n = int(np.prod(shape)) if shape else 1
    u = rng.uniform(size=(2, n))
    z = np.sqrt(-2.0 * log(1.0 - u[0])) * cos((2.0 * PI) * u[1])
    return float(z[0]) if not shape else z.reshape(shape)

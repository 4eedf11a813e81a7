"""core.portable: accurate enough for the sim, and the generators' bytes the same whatever
the processor's SIMD, FMA and BLAS kernels.

The second part runs test/unit/generator_pieces.py (a small piece of every sample-bag
generator's output, as md5s) in subprocesses: as the machine is, and with numpy's
dispatched SIMD paths switched off (NPY_DISABLE_CPU_FEATURES), glibc's FMA variants of
libm switched off (GLIBC_TUNABLES) and OpenBLAS told to use another processor's kernels
(OPENBLAS_CORETYPE). Before core.portable each of the three changed the bytes on an
AVX-512 machine (the route by libm and BLAS, the LiDAR ranges by numpy's float32 sin and
by BLAS); OPENBLAS_CORETYPE is set here only because BLAS is shown to matter.
"""

import progress  # (test/progress.py: no deadline, a stall)
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from subt_scoring.core import portable

PIECES = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'generator_pieces.py')


def test_functions_match_numpy():
    rng = np.random.RandomState(0)
    x = rng.uniform(-3000.0, 3000.0, 100000)
    s, c = portable.sincos(x)
    assert np.abs(s - np.sin(x)).max() < 1e-15 and np.abs(c - np.cos(x)).max() < 1e-15
    s32, c32 = portable.sincos32(x)
    assert s32.dtype == np.float32
    assert np.abs(s32 - np.sin(x)).max() < 5e-7 and np.abs(c32 - np.cos(x)).max() < 5e-7
    y = rng.uniform(-40.0, 40.0, 100000)
    assert np.abs(portable.exp(y) / np.exp(y) - 1.0).max() < 1e-15
    z = np.exp(rng.uniform(-30.0, 30.0, 100000))
    assert np.abs(portable.log(z) - np.log(z)).max() < 1e-15
    assert np.abs(portable.power(z, 0.75) / z ** 0.75 - 1.0).max() < 1e-13
    assert np.abs(portable.atan(y) - np.arctan(y)).max() < 1e-15
    yy = np.concatenate([y, [0.0, 0.0, 1.0, -1.0, 0.0, 3.0, -2.0]])
    xx = np.concatenate([x / 100.0, [0.0, 1.0, 0.0, 0.0, -1.0, -2.0, -2.0]])
    assert np.abs(portable.atan2(yy, xx) - np.arctan2(yy, xx)).max() < 1e-15


def test_scalars_match_math_and_arrays():
    for v in (0.0, 1e-9, 0.5, 1.0, -2.5, 7.0, 123.456, -3000.0):
        assert abs(portable.sin(v) - math.sin(v)) < 1e-15
        assert abs(portable.cos(v) - math.cos(v)) < 1e-15
        assert abs(portable.atan(v) - math.atan(v)) < 1e-15
        assert abs(portable.exp(v / 100.0) - math.exp(v / 100.0)) < 1e-14
        assert portable.sin(v) == float(portable.sin(np.array([v]))[0])
        for w in (0.0, 1.0, -1.0, 0.3, -250.0):
            assert abs(portable.atan2(v, w) - math.atan2(v, w)) < 1e-15, (v, w)
    assert isinstance(portable.sin(0.3), float) and isinstance(portable.atan2(1.0, 2.0), float)


def test_matmul_and_norm():
    rng = np.random.RandomState(3)
    A, B, v = rng.standard_normal((5, 4, 4)), rng.standard_normal((4, 4)), rng.standard_normal(4)
    assert np.abs(portable.matmul(A, B) - A @ B).max() < 1e-14
    assert np.abs(portable.matmul(B, v) - B @ v).max() < 1e-14
    assert np.abs(portable.matmul(v, B) - v @ B).max() < 1e-14
    assert portable.matmul(v, v).shape == () and abs(portable.matmul(v, v) - v @ v) < 1e-14
    assert portable.matmul(B.astype(np.float32), B.astype(np.float32)).dtype == np.float32
    assert abs(portable.norm(v) - np.linalg.norm(v)) < 1e-15
    assert np.abs(portable.norm(A, axis=-1) - np.linalg.norm(A, axis=-1)).max() < 1e-15


def test_standard_normal():
    z = portable.standard_normal(np.random.RandomState(5), 200000)
    assert abs(z.mean()) < 0.01 and abs(z.std() - 1.0) < 0.01
    assert np.array_equal(z[:10], portable.standard_normal(np.random.RandomState(5), 200000)[:10])
    assert isinstance(portable.standard_normal(np.random.RandomState(5)), float)


def _dispatched():
    """numpy's dispatched CPU features this processor has (those that can be disabled)."""
    from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    return [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]


AVX512 = ('AVX512F', 'AVX512CD', 'AVX512_SKX', 'AVX512_CLX', 'AVX512_CNL', 'AVX512_ICL')

# what the subprocess reports besides the pieces: numpy's features as it sees them, and
# OpenBLAS's kernel (openblas_get_corename), so a switch that did not take is seen
_WITNESS = r'''
import ctypes, json, sys
from numpy.core._multiarray_umath import __cpu_features__
core = None
for lib in ("libblas.so.3", "libopenblas.so.0"):
    try:
        f = ctypes.CDLL(lib).openblas_get_corename
        f.restype = ctypes.c_char_p
        core = f().decode()
        break
    except (OSError, AttributeError):
        pass
print(json.dumps({"features": {k: bool(v) for k, v in __cpu_features__.items()}, "blas": core}))
'''


def _variants():
    feats = _dispatched()
    avx512 = [f for f in AVX512 if f in feats]
    out = {'as is': {}}
    out['no numpy dispatch, no libm FMA, baseline BLAS'] = {
        'NPY_DISABLE_CPU_FEATURES': ' '.join(feats),
        'GLIBC_TUNABLES': 'glibc.cpu.hwcaps=-AVX2,-FMA,-FMA4,-AVX512F,-AVX512DQ',
        'OPENBLAS_CORETYPE': 'Prescott', 'JSIMD_FORCENONE': '1'}
    if avx512:
        # issue 22's measurement: numpy without its AVX-512 paths; Haswell's BLAS kernels
        out['no AVX-512 in numpy, Haswell BLAS'] = {'NPY_DISABLE_CPU_FEATURES': ' '.join(avx512),
                                                    'OPENBLAS_CORETYPE': 'Haswell'}
    return out


def _run(code_or_path, env_extra, args=()):
    env = dict(os.environ)
    env.pop('NPY_DISABLE_CPU_FEATURES', None)
    env.update(env_extra)
    cmd = [sys.executable] + (['-c', code_or_path] if '\n' in code_or_path else [code_or_path])
    p = progress.run(cmd + list(args), env=env, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


@pytest.fixture(scope='module')
def fingerprints():
    return {name: (_run(_WITNESS, env), _run(PIECES, env))
            for name, env in _variants().items()}


def test_the_switches_take_effect(fingerprints):
    (base_w, _), = [v for k, v in fingerprints.items() if k == 'as is']
    for name, env in _variants().items():
        witness, _ = fingerprints[name]
        for f in env.get('NPY_DISABLE_CPU_FEATURES', '').split():
            assert base_w['features'][f] and not witness['features'][f], (name, f)
        if env.get('OPENBLAS_CORETYPE') and witness['blas'] is not None:
            assert witness['blas'].lower() == env['OPENBLAS_CORETYPE'].lower(), (name, witness)


def test_generators_make_the_same_bytes_everywhere(fingerprints):
    base = fingerprints['as is'][1]
    assert sorted(base) == ['camera', 'course_cloud', 'course_runs', 'sample_sr', 'sr_lidar',
                            'sr_team', 'subt_challenge']
    for name, (_, pieces) in fingerprints.items():
        differ = sorted(k for k in base if pieces[k] != base[k])
        assert not differ, '%s: %s differ from the machine as it is' % (name, ', '.join(differ))

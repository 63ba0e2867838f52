"""The CPU settings a test pass asks for are the ones its libraries run: ``OPENBLAS_CORETYPE``
(the OpenBLAS kernel numpy's LAPACK and BLAS calls run) and ``OPENCV_CPU_DISABLE`` (the SIMD
code OpenCV may dispatch to). CI's second pass of the ``numeric`` tests sets both, as a machine
of another kind would run them; without either, these tests have nothing to check."""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

pytestmark = pytest.mark.numeric

#: OpenCV's ids of the features OPENCV_CPU_DISABLE names (cv::CpuFeatures, core/cvdef.h).
OPENCV_FEATURES = {"SSE4_1": 6, "SSE4_2": 7, "POPCNT": 8, "FP16": 9, "AVX": 10, "AVX2": 11, "FMA3": 12}
_CORENAME = (
    "import ctypes, sys; sys.path.insert(0, {here!r}); "
    "from test_cpu_settings import openblas_kernel; print(openblas_kernel())"
)


def openblas_kernel() -> str | None:
    """The name of the kernel numpy's OpenBLAS runs (None: numpy's wheel has no OpenBLAS of its own)."""
    libs = sorted((Path(np.__file__).parent.parent / "numpy.libs").glob("lib*openblas*.so*"))
    if not libs:
        return None
    lib = ctypes.CDLL(str(libs[0]))
    for name in ("scipy_openblas_get_corename64_", "openblas_get_corename64_", "openblas_get_corename"):
        if hasattr(lib, name):
            corename = getattr(lib, name)
            corename.restype = ctypes.c_char_p
            return corename().decode()
    return None


@pytest.mark.skipif("OPENBLAS_CORETYPE" not in os.environ, reason="no OPENBLAS_CORETYPE asked for")
def test_openblas_runs_the_kernel_asked_for():
    asked, running = os.environ["OPENBLAS_CORETYPE"], openblas_kernel()
    if running is None:
        pytest.skip("numpy's OpenBLAS is not in numpy.libs: which kernel runs cannot be asked")
    if running.lower() != asked.lower():
        # OpenBLAS may run another name for a kernel (Zen runs Haswell's); it must not be the default
        env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
        code = _CORENAME.format(here=str(Path(__file__).parent))
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
        assert running != done.stdout.strip(), f"OPENBLAS_CORETYPE={asked}, but OpenBLAS runs its default {running}"


@pytest.mark.skipif("OPENCV_CPU_DISABLE" not in os.environ, reason="no OPENCV_CPU_DISABLE asked for")
def test_opencv_dispatches_to_none_of_the_features_disabled():
    names = [n.strip().upper() for n in os.environ["OPENCV_CPU_DISABLE"].split(",") if n.strip()]
    known = [n for n in names if n in OPENCV_FEATURES]
    assert known, f"none of OPENCV_CPU_DISABLE={os.environ['OPENCV_CPU_DISABLE']} is a feature this test knows"
    assert not any(cv2.checkHardwareSupport(OPENCV_FEATURES[n]) for n in known), cv2.getCPUFeaturesLine()

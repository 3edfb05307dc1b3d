"""wakesteer.common.angles: the ranges at the +-180 and 0/360 seams, exactness in range, scalars and
arrays alike, and the same bits as the C/C++ helper (common/include/wakesteer/angles.h), which the
controller's observation uses where the trainer's obs.py uses this one."""
import math
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

from wakesteer.common.angles import wrap180_deg, wrap360_deg

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
BELOW_180 = math.nextafter(180.0, 0.0)
PAST_M180 = math.nextafter(-180.0, -math.inf)

# Inputs for both sides: the seams and their neighbours, -0, tiny negatives, large values, a sweep.
CASES = [180.0, -180.0, 540.0, -540.0, 360.0, -360.0, 0.0, -0.0, -1e-20, 1e-20, BELOW_180, PAST_M180,
         math.nextafter(360.0, 0.0), math.nextafter(-360.0, 0.0), 1e6 + 0.5, -1e6 - 0.25, 1e17, 12345.678,
         -190.0, 190.0] + [i * 0.37 + 1e-9 * (i % 5) for i in range(-3000, 3001)]


def test_seams_and_ranges():
    assert wrap180_deg(180.0) == -180.0 and wrap180_deg(-180.0) == -180.0 and wrap180_deg(540.0) == -180.0
    assert wrap180_deg(BELOW_180) == BELOW_180                    # in range: itself, bit for bit
    assert 179.9 < wrap180_deg(PAST_M180) < 180.0                 # just past -180: just below +180
    assert wrap360_deg(360.0) == 0.0 and wrap360_deg(-90.0) == 270.0
    assert wrap360_deg(-1e-20) == 0.0                             # -tiny + 360 rounds to 360: 0
    assert math.copysign(1.0, wrap360_deg(-0.0)) == 1.0           # no -0 compass direction
    assert math.isnan(wrap180_deg(math.inf)) and math.isnan(wrap360_deg(math.nan))
    a180, a360 = wrap180_deg(np.array(CASES)), wrap360_deg(np.array(CASES))
    assert np.all((a180 >= -180.0) & (a180 < 180.0)) and np.all((a360 >= 0.0) & (a360 < 360.0))
    inside = np.array([-180.0 <= x < 180.0 for x in CASES])
    assert np.array_equal(a180[inside], np.array(CASES)[inside])
    # scalars and arrays: the same bits
    assert [wrap180_deg(x) for x in CASES] == a180.tolist()
    assert [wrap360_deg(x) for x in CASES] == a360.tolist()
    assert isinstance(wrap180_deg(np.float32(3.0)), float) and wrap360_deg(np.zeros((2, 3))).shape == (2, 3)


def test_same_bits_as_the_c_helper(tmp_path):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.fail("no C compiler")
    src = tmp_path / "wrap.c"
    src.write_text('#include <stdio.h>\n#include <stdlib.h>\n#include "wakesteer/angles.h"\n'
                   'int main(void) { char s[64];\n'
                   '  while (scanf("%63s", s) == 1) { double x = strtod(s, NULL);\n'
                   '    printf("%a %a\\n", wakesteer_wrap180_deg(x), wakesteer_wrap360_deg(x)); }\n'
                   '  return 0; }\n')
    exe = tmp_path / "wrap"
    subprocess.run([cc, "-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Werror", "-I",
                    str(REPO_ROOT / "common" / "include"), str(src), "-o", str(exe), "-lm"], check=True)
    out = subprocess.run([str(exe)], input="\n".join(float.hex(x) for x in CASES), capture_output=True,
                         text=True, check=True).stdout.split("\n")
    for x, line in zip(CASES, out):
        c180, c360 = (float.fromhex(v) for v in line.split())
        assert (c180, math.copysign(1, c180)) == (wrap180_deg(x), math.copysign(1, wrap180_deg(x))), x
        assert (c360, math.copysign(1, c360)) == (wrap360_deg(x), math.copysign(1, wrap360_deg(x))), x
    assert len([line for line in out if line]) == len(CASES)

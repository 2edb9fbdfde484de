"""Natural frequencies of a circuit and its stability (circuitlab.analysis.stability).

Oracles: the equal-component Sallen-Key low-pass with a VCVS of gain K, whose denominator is
``(s RC)^2 + (3 - K) s RC + 1`` (poles ``w0 (-(3-K)/2 +- j sqrt(1 - ((3-K)/2)^2))``, unstable for
K > 3); a lossless LC tank (``+-j/sqrt(LC)``, on the axis: marginal, not unstable); and ngspice's
own pole-zero analysis (``pz ... pol``) of the same netlists.
"""

from __future__ import annotations

import re
import subprocess

import numpy as np
import pytest

from circuitlab.analysis.stability import natural_frequencies
from circuitlab.netlist.circuit import Circuit
from support import HAVE_NGSPICE

R, C = 10e3, 10e-9
W0 = 1 / (R * C)


def _sallen_key(gain: float) -> str:
    return f"""* Sallen-Key low-pass, VCVS gain {gain}
V1 in 0 dc 0 ac 1
R1 in a {R:g}
R2 a b {R:g}
C1 a out {C:g}
C2 b 0 {C:g}
E1 out 0 b 0 {gain}
.end
"""


def _closed_form(gain: float) -> np.ndarray:
    return np.sort_complex(np.roots([1 / W0**2, (3 - gain) / W0, 1]))


@pytest.mark.parametrize("gain", [1.5, 2.0, 2.9, 4.0, 5.5])
def test_sallen_key_poles_match_the_closed_form(gain):
    result = natural_frequencies(Circuit.from_spice(_sallen_key(gain)))
    np.testing.assert_allclose(np.sort_complex(result.poles), _closed_form(gain), rtol=1e-9)
    assert result.is_stable == (gain < 3)
    # -Re(s)/|s| is (3 - K)/2 for a complex pair and -1 for real poles in the right half-plane
    assert result.min_damping_ratio == pytest.approx(max((3 - gain) / 2, -1.0), abs=1e-9)


def test_unstable_poles_are_the_right_half_plane_pair():
    result = natural_frequencies(Circuit.from_spice(_sallen_key(4.0)))
    assert len(result.unstable) == 2
    np.testing.assert_allclose(result.unstable.real, [W0 / 2, W0 / 2], rtol=1e-9)
    exported = result.to_dict()
    assert exported["stable"] is False and len(exported["unstable_hz"]) == 2


def test_lossless_tank_is_marginal_not_unstable():
    text = "* LC tank\nI1 0 a ac 1\nL1 a 0 1m\nC1 a 0 1u\n.end\n"
    result = natural_frequencies(Circuit.from_spice(text))
    np.testing.assert_allclose(np.abs(result.poles), [1 / np.sqrt(1e-3 * 1e-6)] * 2, rtol=1e-9)
    assert result.is_stable
    assert result.min_damping_ratio == pytest.approx(0.0, abs=1e-9)


def test_independent_blocks_give_the_union_of_their_poles():
    second = f"""V2 in2 0 dc 0 ac 1
R21 in2 a2 {R:g}
R22 a2 b2 {R:g}
C21 a2 out2 {C:g}
C22 b2 0 {C:g}
E2 out2 0 b2 0 4
.end
"""
    two = _sallen_key(2.0).replace(".end\n", second)
    result = natural_frequencies(Circuit.from_spice(two))
    expected = np.sort_complex(np.concatenate([_closed_form(2.0), _closed_form(4.0)]))
    np.testing.assert_allclose(np.sort_complex(result.poles), expected, rtol=1e-9)
    assert len(result.unstable) == 2


def _ngspice_poles(text: str, tmp_path) -> np.ndarray:
    deck = text.replace(".end\n", ".control\npz in 0 out 0 vol pol\nprint all\n.endc\n.end\n")
    path = tmp_path / "pz.cir"
    path.write_text(deck)
    output = subprocess.run(["ngspice", "-b", str(path)], capture_output=True, text=True, timeout=60).stdout
    pairs = re.findall(r"pole\(\d+\) = ([-+0-9.e]+),([-+0-9.e]+)", output)
    return np.sort_complex(np.array([complex(float(a), float(b)) for a, b in pairs]))


@pytest.mark.skipif(not HAVE_NGSPICE, reason="ngspice is not installed")
@pytest.mark.parametrize("gain", [2.0, 4.0])
def test_poles_match_ngspice_pole_zero_analysis(gain, tmp_path):
    ours = np.sort_complex(natural_frequencies(Circuit.from_spice(_sallen_key(gain))).poles)
    theirs = _ngspice_poles(_sallen_key(gain), tmp_path)
    assert theirs.size == 2
    # ngspice prints 7 significant digits
    np.testing.assert_allclose(ours, theirs, rtol=1e-6)


def test_ac_analysis_warns_about_an_unstable_circuit_and_not_a_stable_one():
    import warnings

    from circuitlab.analysis.ac import ac_analysis
    from circuitlab.errors import NumericalWarning

    with pytest.warns(NumericalWarning, match=r"V\(out\) is unstable: 2 natural frequencies lie in the right "
                                              r"half-plane .* as exp\(5000 t\)"):
        ac_analysis(Circuit.from_spice(_sallen_key(4.0)), node="out")
    with warnings.catch_warnings():
        warnings.simplefilter("error", NumericalWarning)
        ac_analysis(Circuit.from_spice(_sallen_key(2.0)), node="out")


@pytest.mark.parametrize("gain", [2.0, 4.0, 5.5])
def test_numpy_only_right_half_plane_roots_match_the_closed_form(gain):
    from circuitlab.analysis.mna import assemble
    from circuitlab.analysis.linear import prepare
    from circuitlab.analysis.stability import right_half_plane_roots

    system = assemble(prepare(Circuit.from_spice(_sallen_key(gain))))
    expected = _closed_form(gain)
    expected = expected[expected.real > 0]
    np.testing.assert_allclose(np.sort_complex(right_half_plane_roots(system.G, system.C)),
                               np.sort_complex(expected), rtol=1e-9)

"""The paper's claims on the single-process reference loop (the same pure blocks as the nodes)."""

import numpy as np
import pytest
from sc_system.reference_loop import make_setup, run_reference


def _final_error(mode, case, duration=3.0):
    setup = make_setup(mode, case)
    trace = run_reference(setup, duration)
    return trace, trace["slider_position"][-1] - setup.target_position


@pytest.mark.parametrize("case", ["nominal", "load", "load_disturbance"])
def test_paper_claims_on_the_reference_loop(case):
    adaptive, adaptive_err = _final_error("adaptive", case)
    robust, robust_err = _final_error("robust", case)
    assert adaptive["sliding_surface"][0] == pytest.approx(-10.48, abs=1e-3)  # theta* from X* = 0.4425 m
    assert abs(adaptive_err) < 0.5e-3  # within 0.5 mm of the target after 3 s
    assert abs(adaptive["sliding_surface"][-1]) < 0.01 * 10.48  # S has decayed towards zero
    if case == "nominal":
        assert abs(robust_err) < 0.1e-3  # the nominal model is exact: the robust law converges
    else:
        assert abs(robust_err) > 2 * abs(adaptive_err)  # the model mismatch leaves a steady error
    assert np.abs(adaptive["iq_ref"]).max() == pytest.approx(5.24, abs=0.05)  # peak iq* near 5 A

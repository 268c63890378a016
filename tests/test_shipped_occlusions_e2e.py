"""The shipped occlusion scenarios (pial collaterals, docs/model.md "Collaterals") over the
three transports, like tests/test_shipped_scenarios_e2e.py (whose worker runs the paper's
scenarios meanwhile): the same physics bit for bit, and with the full model (heart, CAM, 1D,
inversion) what docs/validation.md ("Collaterals") reports."""
import pytest

from cowtest import (check_model_and_status, check_same_physics, is_occlusion,
                     TransportRuns, shipped_scenarios)

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.xdist_group("shipped_occlusions")]
SCENARIOS = [n for n in shipped_scenarios() if is_occlusion(n)]


@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    return TransportRuns(tmp_path_factory.mktemp("occlusions"), SCENARIOS)


def _s(shipped, name):
    return shipped[name]["processes"][1]


@pytest.mark.parametrize("name", SCENARIOS)
def test_same_physics_on_every_transport(shipped, name):
    check_same_physics(shipped[name])
    check_model_and_status(name, shipped[name])


def test_occlusion_scenarios_full_model(shipped):
    """The occlusion scenarios with the full model (heart, CAM, 1D, inversion): M1 occlusion
    retains more of the MCA territory's flow the better the collaterals; after an ICA
    occlusion a competent circle keeps the hemisphere perfused and an incompetent one does
    not; after a basilar occlusion both PCoAs carry flow backwards into the posterior circle."""
    kept = [_s(shipped, f"m1_occlusion_grade{g}")["collaterals"]["territories"]["RMCA"]
            ["retained"] for g in range(5)]
    assert kept[0] < 1e-12 and all(b > a for a, b in zip(kept, kept[1:])), kept
    assert _s(shipped, "m1_occlusion_grade0")["collaterals"]["cut_off_territories"] == ["RMCA"]
    good = _s(shipped, "ica_occlusion")["collaterals"]["territories"]
    bad = _s(shipped, "ica_occlusion_incompetent_circle")["collaterals"]["territories"]
    assert good["RMCA"]["retained"] > 0.9 and good["RACA"]["retained"] > 0.9
    assert bad["RMCA"]["retained"] < 0.6 and bad["RACA"]["retained"] < 0.6
    assert _s(shipped, "ica_occlusion")["communicating"]["ACoA"]["direction"] == "left_to_right"
    ba = _s(shipped, "basilar_occlusion")
    for side in ("RPCoA", "LPCoA"):
        assert ba["communicating"][side]["direction"] == "anterior_to_posterior"
    for t in ("RPCA", "LPCA"):
        assert ba["collaterals"]["territories"][t]["retained"] > 0.9
        assert ba["attribution"][t]["RVA"] == 0.0 and ba["attribution"][t]["LVA"] == 0.0

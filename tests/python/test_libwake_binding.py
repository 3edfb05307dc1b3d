"""The Python binding: errors surface as exceptions with the library's message, batch equals single
evaluations, the delay layer behaves as the paper's Eq. (1)."""
import numpy as np
import pytest

from wakesteer.libwake import LibwakeError, WakeModel, model_names

ROW_X = [0.0, 891.5, 1783.0]
ROW_Y = [0.0, 0.0, 0.0]


def test_model_names():
    assert model_names() == ["bastankhah-jimenez", "niayifar-jimenez", "niayifar-jimenez-crespo",
                             "bastankhah-hill"]
    with pytest.raises(LibwakeError, match="unknown model"):
        WakeModel("jensen")


def test_errors_are_raised():
    wm = WakeModel("niayifar-jimenez", max_turbines=3)
    with pytest.raises(LibwakeError, match="capacity"):
        wm.set_layout([0, 1, 2, 3], [0, 0, 0, 0])
    wm.set_layout(ROW_X, ROW_Y)
    with pytest.raises(LibwakeError, match="non-finite"):
        wm.evaluate(float("nan"), 270, 0.07)
    with pytest.raises(LibwakeError, match="range"):
        wm.evaluate(10, 270, -0.1)
    with pytest.raises(ValueError):
        wm.evaluate(10, 270, 0.07, yaw_deg=[0, 0])


def test_batch_matches_single():
    wm = WakeModel("niayifar-jimenez")
    wm.set_layout(ROW_X, ROW_Y)
    rng = np.random.default_rng(3)
    yaw = rng.uniform(-30, 30, size=(50, 3))
    wd = rng.uniform(260, 280, size=50)
    batch = wm.evaluate_batch(yaw, 10.0, wd, 0.07)
    for k in range(50):
        single = wm.evaluate(10.0, wd[k], 0.07, yaw[k])
        np.testing.assert_array_equal(batch.power_w[k], single.power_w)
        np.testing.assert_array_equal(batch.ct[k], single.ct)


def test_ti_acts_only_where_the_model_uses_it():
    """The MPC's default must respond to a TI estimate; PyWake's default Bastankhah must not."""
    for model, responds in (("niayifar-jimenez", True), ("bastankhah-jimenez", False)):
        wm = WakeModel(model)
        wm.set_layout(ROW_X, ROW_Y)
        low = wm.evaluate(10, 270, 0.05).power_w
        high = wm.evaluate(10, 270, 0.10).power_w
        assert (abs(high[2] - low[2]) > 1e4) == responds, model


def test_delay_matrix_and_delayed_power():
    wm = WakeModel("niayifar-jimenez")
    wm.set_layout(ROW_X, ROW_Y)
    delay_s, steps = wm.delay_matrix(10.0, 270.0, 5.0)
    assert delay_s[0, 1] == pytest.approx(89.15)
    assert delay_s[0, 2] == pytest.approx(178.3)
    assert steps[0, 1] == 18 and steps[0, 2] == 36 and steps[1, 0] == 0
    # A constant trajectory gives the steady answer.
    traj = np.tile([20.0, 10.0, 0.0], (60, 1))
    p = wm.evaluate_delayed(10, 270, 0.07, traj, 59, steps)
    np.testing.assert_allclose(p, wm.evaluate(10, 270, 0.07, [20, 10, 0]).power_w, rtol=1e-12)
    # Ten steps after a yaw step of turbine 0 only turbine 0 has changed.
    traj = np.zeros((60, 3))
    traj[40:, 0] = 20.0
    p = wm.evaluate_delayed(10, 270, 0.07, traj, 50, steps)
    steady0 = wm.evaluate(10, 270, 0.07, [0, 0, 0]).power_w
    steady20 = wm.evaluate(10, 270, 0.07, [20, 0, 0]).power_w
    assert p[0] == pytest.approx(steady20[0])
    np.testing.assert_allclose(p[1:], steady0[1:], rtol=1e-12)

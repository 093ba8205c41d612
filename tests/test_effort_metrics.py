"""The muscled wearer's effort metrics (exo_gym.experiments.metrics.effort_metrics): summed and RMS activation per
episode and over episodes; logs without muscles keep exactly their keys."""

import numpy as np
import pytest

from exo_gym.experiments.metrics import EpisodeLog, effort_metrics, summarize


def _log(seed: int, activation: np.ndarray | None) -> EpisodeLog:
    T = 4
    z = np.zeros(T)
    return EpisodeLog(
        seed=seed,
        t=np.arange(1, T + 1) * 0.01,
        step_time=np.full(T, 1e-3),
        pos_error=z,
        ori_error=z,
        pos_error_xyz=np.zeros((T, 3)),
        desired_pos=np.zeros((T, 3)),
        actual_pos=np.zeros((T, 3)),
        torque=np.zeros((T, 7)),
        human_wrench=np.zeros((T, 6)),
        min_eig_L=np.full(T, np.nan),
        **({} if activation is None else {"muscle_activation": activation}),
    )


def test_effort_of_known_activations():
    a = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0]])
    got = effort_metrics(a)
    assert got["summed_activation"] == pytest.approx(1.5)  # (0 + 1 + 2 + 3) / 4
    assert got["peak_summed_activation"] == pytest.approx(3.0)
    assert got["rms_activation"] == pytest.approx(np.sqrt(6 / 12))
    assert effort_metrics(np.zeros((0, 0))) == {}


def test_logs_without_muscles_keep_their_keys_and_summaries_aggregate():
    plain = _log(0, None).metrics()
    assert not any("activation" in k for k in plain)
    logs = [_log(0, np.full((4, 5), 0.2)), _log(1, np.full((4, 5), 0.4))]
    per = [lg.metrics() for lg in logs]
    assert set(per[0]) - set(plain) == {"summed_activation", "peak_summed_activation", "rms_activation"}
    s = summarize(logs)
    assert s["summed_activation"] == pytest.approx(1.5)  # mean of 1.0 and 2.0
    assert s["summed_activation_std"] == pytest.approx(0.5)
    assert s["peak_summed_activation"] == pytest.approx(2.0)
    assert s["rms_activation"] == pytest.approx(np.sqrt((0.04 + 0.16) / 2))
    assert "summed_activation" not in summarize([_log(0, None)])

"""Buffers stay bounded; checkpoints round-trip weights only and refuse the wrong model."""

from __future__ import annotations

import copy
import subprocess
import sys

import numpy as np
import pytest
import torch

from taspl_core.method import checkpoints
from taspl_core.method.buffers import experience_buffer
from taspl_core.method.models import (
    FdmEnsemble,
    ForwardModel,
    StateActionPolicy,
    TaskPolicy,
    Trainer,
    action_loss,
    fdm_loss,
    policy_loss,
)


def test_ring_buffer_is_bounded_and_keeps_the_newest_rows():
    buf = experience_buffer(2, capacity=5)
    for i in range(12):
        buf.add(np.array([i, i]), i % 2, np.array([i + 1, i + 1]))
    assert len(buf) == 5
    s, a, _ = buf.all()
    assert a.dtype == np.int64
    assert sorted(s[:, 0].tolist()) == [7, 8, 9, 10, 11]
    s, _, s2 = buf.sample(64, np.random.default_rng(0))
    assert s.shape == (64, 2) and np.all(s2 - s == 1)
    with pytest.raises(ValueError, match="empty"):
        experience_buffer(2, 3).sample(1, np.random.default_rng(0))


def test_untrained_task_policy_asks_to_stay_near_the_current_observation_scale():
    torch.manual_seed(0)
    pol = TaskPolicy(2, (8,), (1.0, 1.0), (0.1, 0.1))
    o = np.array([0.5, -0.5])
    assert np.all(np.abs(pol.predict(o) - o) < 0.2)  # at most ~ one e_o step
    with torch.no_grad():
        ref = pol(torch.tensor(o, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(pol.predict(o), ref, rtol=1e-5, atol=1e-6)


def test_a_copied_model_acts_with_its_own_trained_weights():
    torch.manual_seed(0)
    pol = StateActionPolicy(2, 2, (8,), (1.0, 1.0))
    clone = copy.deepcopy(pol)
    trainer = Trainer(clone, 0.05)
    s = np.array([[0.3, -0.2]])
    for _ in range(100):
        trainer.step(action_loss(clone, s, np.array([1 - pol.act(s[0])])))
    assert clone.act(s[0]) != pol.act(s[0])
    with torch.no_grad():
        assert clone.act(s[0]) == int(clone(torch.tensor(s, dtype=torch.float32)).argmax())


def test_policy_and_fdm_checkpoints_round_trip_separately(tmp_path):
    torch.manual_seed(0)
    pol = TaskPolicy(4, (32, 32), (1.0, 1.0, 0.1, 1.0), (0.02, 0.3, 0.02, 0.5))
    fdm = ForwardModel(4, 2, (16, 16), (1.0, 1.0, 0.1, 1.0), (0.02, 0.2, 0.02, 0.3))
    checkpoints.save(tmp_path / "pi_o.pt", pol, "CartPole-v1", ("x", "xd", "th", "thd"))
    checkpoints.save(tmp_path / "f.pt", fdm, "CartPole-v1")
    pol2, meta = checkpoints.load(tmp_path / "pi_o.pt", "policy", "CartPole-v1", obs_dim=4)
    fdm2, _ = checkpoints.load(tmp_path / "f.pt", "fdm", "CartPole-v1", state_dim=4, num_actions=2)
    o = np.array([0.1, 0.2, 0.01, -0.3])
    np.testing.assert_allclose(pol2.predict(o), pol.predict(o))
    np.testing.assert_allclose(fdm2.predict_all(o), fdm.predict_all(o))
    assert meta["task"] == "CartPole-v1" and meta["hidden"] == [32, 32]


def test_checkpoint_refuses_wrong_dimensions_kind_and_task(tmp_path):
    pi_s = StateActionPolicy(4, 2, (16,), (1.0,) * 4)
    checkpoints.save(tmp_path / "pi_s.pt", pi_s, "CartPole-v1")
    with pytest.raises(checkpoints.CheckpointError, match="num_actions is 2, this task needs 3"):
        checkpoints.load(tmp_path / "pi_s.pt", "state_action_policy", "CartPole-v1", num_actions=3)
    with pytest.raises(checkpoints.CheckpointError, match="expected 'fdm'"):
        checkpoints.load(tmp_path / "pi_s.pt", "fdm", "CartPole-v1")
    with pytest.raises(checkpoints.CheckpointError, match="for task 'CartPole-v1', not 'car'"):
        checkpoints.load(tmp_path / "pi_s.pt", "state_action_policy", "car")


def test_checkpoint_without_its_task_key_is_refused(tmp_path):
    pol = TaskPolicy(2, (8,), (1.0, 1.0), (0.1, 0.1))
    checkpoints.save(tmp_path / "p.pt", pol, "car_balance")
    blob = torch.load(tmp_path / "p.pt", weights_only=True)
    del blob["meta"]["task"]
    torch.save(blob, tmp_path / "p.pt")
    with pytest.raises(checkpoints.CheckpointError, match="trained for task None"):
        checkpoints.load(tmp_path / "p.pt", "policy", "car_balance", obs_dim=2)


def test_non_finite_weights_are_neither_loaded_nor_saved(tmp_path):
    pol = TaskPolicy(2, (8,), (1.0, 1.0), (0.1, 0.1))
    checkpoints.save(tmp_path / "p.pt", pol, "car_balance")
    blob = torch.load(tmp_path / "p.pt", weights_only=True)
    key = next(k for k, v in blob["state_dict"].items() if v.is_floating_point() and v.ndim == 2)
    blob["state_dict"][key][0, 0] = float("nan")
    torch.save(blob, tmp_path / "nan.pt")
    with pytest.raises(checkpoints.CheckpointError, match=rf"nan\.pt: {key} holds non-finite"):
        checkpoints.load(tmp_path / "nan.pt", "policy", "car_balance", obs_dim=2)
    good = (tmp_path / "p.pt").read_bytes()
    with torch.no_grad():
        next(pol.parameters()).fill_(float("inf"))
    with pytest.raises(checkpoints.CheckpointError, match="not saved"):
        checkpoints.save(tmp_path / "p.pt", pol, "car_balance")
    assert (tmp_path / "p.pt").read_bytes() == good


@pytest.mark.parametrize(
    "damage, reason",
    [
        (lambda b: b[: len(b) // 2], "truncated"),
        (lambda b: b[:100], "truncated"),
        (lambda b: b"", "truncated"),
        (lambda b: b"\x00garbage", "truncated"),
    ],
)
def test_damaged_checkpoint_is_one_line_naming_the_file(tmp_path, damage, reason):
    pol = TaskPolicy(2, (8,), (1.0, 1.0), (0.1, 0.1))
    checkpoints.save(tmp_path / "p.pt", pol, "car_balance")
    (tmp_path / "p.pt").write_bytes(damage((tmp_path / "p.pt").read_bytes()))
    with pytest.raises(checkpoints.CheckpointError, match=reason) as caught:
        checkpoints.load(tmp_path / "p.pt", "policy", "car_balance", obs_dim=2)
    message = str(caught.value)
    assert message.startswith(str(tmp_path / "p.pt")) and "\n" not in message


def test_save_version_never_writes_over_an_earlier_file(tmp_path):
    pol = TaskPolicy(2, (8,), (1.0, 1.0), (0.1, 0.1))
    checkpoints.save(tmp_path / "policy.pt", pol, "car_balance")  # a plain file, copied in
    plain = (tmp_path / "policy.pt").read_bytes()
    link = checkpoints.save_version(tmp_path, "policy.pt", 1, pol, "car_balance", ())
    assert link.is_symlink() and link.resolve().name == "policy-0001.pt"
    assert (tmp_path / "policy-0002.pt").read_bytes() == plain  # kept under its own number
    first = link.resolve().read_bytes()
    with torch.no_grad():
        next(pol.parameters()).add_(1.0)
    checkpoints.save_version(tmp_path, "policy.pt", 3, pol, "car_balance", ())
    assert link.resolve().name == "policy-0003.pt"
    assert (tmp_path / "policy-0001.pt").read_bytes() == first
    assert checkpoints.newest_version(tmp_path) == 3
    checkpoints.load(link, "policy", "car_balance", obs_dim=2)


def test_checkpoint_loading_runs_no_pickled_code_and_says_so_without_advice(tmp_path, capsys):
    class Payload:
        def __reduce__(self):
            return (print, ("pwned",))

    torch.save({"meta": Payload(), "state_dict": {}}, tmp_path / "evil.pt")
    with pytest.raises(checkpoints.CheckpointError, match="pickled Python objects; refused") as e:
        checkpoints.load(tmp_path / "evil.pt", "policy", "car_balance")
    assert "weights_only" not in str(e.value) and "pwned" not in capsys.readouterr().out


@pytest.mark.parametrize("kind", ["policy", "ensemble"])
def test_the_trainer_steps_as_torchs_adam_bit_for_bit(kind):
    """The Trainer's Adam is torch.optim.Adam(foreach=False) written out (no torch._dynamo
    import); the same floats in the same order, so every pinned curve stays as it was."""

    def model() -> torch.nn.Module:
        torch.manual_seed(3)
        if kind == "policy":
            return TaskPolicy(2, (32, 32), [1.0, 2.0], [0.1, 0.2])
        return FdmEnsemble([ForwardModel(3, 5, (32,), [1.0] * 3, [0.1] * 3) for _ in range(3)])

    mine, theirs = model(), model()
    trainer = Trainer(mine, lr=0.005)
    adam = torch.optim.Adam(theirs.parameters(), lr=0.005, foreach=False)
    rng = np.random.default_rng(0)
    for _ in range(300):
        if kind == "policy":
            x, y = rng.normal(size=(16, 2)), rng.normal(size=(16, 2))
            losses = [policy_loss(m, x, y) for m in (mine, theirs)]
        else:
            s, a, s2 = rng.normal(size=(16, 3)), rng.integers(0, 5, 16), rng.normal(size=(16, 3))
            losses = [fdm_loss(m, s, a, s2) for m in (mine, theirs)]
        trainer.step(losses[0])
        adam.zero_grad()
        losses[1].backward()
        adam.step()
    for p, q in zip(mine.parameters(), theirs.parameters(), strict=True):
        assert torch.equal(p, q)


def test_a_process_that_trains_never_imports_torchs_compiler():
    """Any torch.optim optimizer imports torch._dynamo on first use: ~2 s of each process's
    start (the learner, every bench worker) for a compiler nothing here runs."""
    code = (
        "import sys, numpy as np, torch\n"
        "from taspl_core.method.models import TaskPolicy, Trainer, policy_loss\n"
        "p = TaskPolicy(2, (8,), [1.0, 1.0], [1.0, 1.0])\n"
        "Trainer(p, 0.01).step(policy_loss(p, np.zeros((4, 2)), np.ones((4, 2))))\n"
        "print('torch._dynamo' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", out.stderr

"""The robot layer's ensemble and buffers and MBPO's SAC alone, then whole MBPO runs on small fast settings:
learning, checkpoint and resume after a kill, and the guard against non-finite numbers."""


import numpy as np
import pytest
import torch

from dyna_robot.mbpo import MBPOConfig, train
from dyna_robot.robot.batched import BatchedMLP
from dyna_robot.errors import NonFiniteError
from dyna_robot.robot.ensemble import ProbabilisticEnsemble, gaussian_nll
from dyna_robot.robot.world import RobotWorld
from dyna_robot.robot.world_models import SimulatorModel
from dyna_robot.seeding import spawn_streams
from dyna_robot.robot.driver import STREAMS
from dyna_robot.robot.replay import ReplayBuffer
from dyna_robot.store.checkpoint import Checkpoint
from dyna_robot.mbpo.sac import SAC

from _killing import run_killed  # tests/_killing.py

torch.set_num_threads(1)

# a run small enough for a test: tiny networks, a 100-step epoch, short trials
TINY = dict(total_steps=300, init_steps=100, epoch_length=100, max_episode_steps=50,
            ensemble_size=3, n_elites=2, model_hidden=32, model_layers=2, model_train_freq=50,
            model_max_epochs=5, rollout_batch=16, rollout_max_length=3, rollout_min_epoch=1,
            rollout_max_epoch=2, updates_per_step=1, sac_hidden=32, sac_batch_size=32,
            eval_every=100, eval_episodes=2, checkpoint_every=100)
CORRIDOR = "S...G\n"  # four cells to the right: a task SAC solves in a few hundred steps


def test_batched_members_equal_a_loop_over_members():
    torch.manual_seed(0)
    net = BatchedMLP(5, 3, 2, hidden=8, layers=2, activation=torch.nn.SiLU)
    x = torch.randn(5, 7, 3)
    together = net(x)
    for m in range(5):
        h = x[m]
        for i, layer in enumerate(net.layers):
            h = h @ layer.weight[m] + layer.bias[m, 0]
            if i < len(net.layers) - 1:
                h = torch.nn.functional.silu(h)
        torch.testing.assert_close(together[m], h)
    # computing chosen members only (the elites) gives their slices of the whole
    chosen = torch.tensor([1, 3])
    torch.testing.assert_close(net(x[chosen], chosen), together[chosen])
    # the same input for every member broadcasts
    torch.testing.assert_close(net(x[0]), net(x[0].expand(5, 7, 3)))


def test_gaussian_nll_on_a_hand_computed_case():
    mean = torch.tensor([[[1.0, 0.0]]])
    logvar = torch.tensor([[[0.0, np.log(4.0)]]])
    target = torch.tensor([[[3.0, 2.0]]])
    # (3-1)^2/1 + 0 = 4 ; (2-0)^2/4 + log 4 = 1 + 1.386 ; mean of the two
    expected = (4.0 + 1.0 + np.log(4.0)) / 2
    assert float(gaussian_nll(mean, logvar, target)) == pytest.approx(expected, rel=1e-6)


def test_ensemble_shapes_and_log_variance_bounds():
    ens = ProbabilisticEnsemble(4, 2, members=7, elites=5, hidden=16, layers=2)
    mean, logvar = ens(torch.randn(10, 4), torch.randn(10, 2))
    assert mean.shape == logvar.shape == (7, 10, 5)  # state change (4) and reward (1)
    assert (logvar <= ens.max_logvar).all() and (logvar >= ens.min_logvar).all()
    g = torch.Generator().manual_seed(0)
    next_obs, reward, disagreement = ens.step(torch.randn(10, 4), torch.randn(10, 2), g)
    assert next_obs.shape == (10, 4) and reward.shape == (10,) and disagreement.shape == (10,)
    assert (disagreement > 0).all()  # untrained members disagree
    with pytest.raises(ValueError):
        ProbabilisticEnsemble(4, 2, members=3, elites=4)


def test_ensemble_learns_a_known_dynamics_and_picks_elites_on_held_out_error():
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (1500, 2)).astype(np.float32)
    act = rng.uniform(-1, 1, (1500, 1)).astype(np.float32)
    next_obs = obs + 0.3 * np.concatenate([act, -act], axis=1) + rng.normal(0, 0.01, (1500, 2))
    reward = obs[:, 0] * act[:, 0]
    ens = ProbabilisticEnsemble(2, 1, members=4, elites=2, hidden=64, layers=2,
                                generator=torch.Generator().manual_seed(0))
    report = ens.fit(obs, act, reward, next_obs.astype(np.float32), rng, max_epochs=60)
    # the targets' own variance is about 0.03 (state change) and 0.11 (reward)
    assert report.holdout_mse < 0.005
    best = np.argsort(report.holdout_mse_members)[:2]
    assert sorted(ens.elite_index.tolist()) == sorted(best.tolist())
    # the learned noise is near the true 0.01 standard deviation on the state
    with torch.no_grad():
        _, logvar = ens(torch.as_tensor(obs[:100]), torch.as_tensor(act[:100]))
    std = torch.exp(0.5 * logvar[ens.elite_index, :, :2]).mean()
    assert 0.003 < float(std) < 0.05


def test_a_refit_keeps_an_epoch_it_trained_not_the_weights_it_started_from():
    """The MBPO reference measures a fit's epochs against each other (its best starts at
    1e10). Measured against the starting weights, which have seen most of the new
    held-out rows, a converged model's refit keeps the old weights: a model that never
    learns the states its data grows into (Pendulum, seed 4)."""
    rng = np.random.default_rng(1)
    obs = rng.uniform(-1, 1, (600, 2)).astype(np.float32)
    act = rng.uniform(-1, 1, (600, 1)).astype(np.float32)
    noise = rng.normal(0, 0.05, (600, 2))
    next_obs = (obs + 0.3 * np.concatenate([act, -act], axis=1) + noise).astype(np.float32)
    reward = (obs[:, 0] * act[:, 0]).astype(np.float32)
    ens = ProbabilisticEnsemble(2, 1, members=4, elites=2, hidden=32, layers=2,
                                generator=torch.Generator().manual_seed(0))
    ens.fit(obs, act, reward, next_obs, rng, max_epochs=None)  # to convergence
    before = [p.detach().clone() for p in ens.net.parameters()]
    report = ens.fit(obs, act, reward, next_obs, rng, max_epochs=3)
    assert report.epochs == 3
    for kept, now in zip(before, ens.net.parameters()):
        changed = (kept != now.detach()).flatten(1).any(dim=1)  # per member
        assert changed.all(), "a member kept the weights its fit started from"


def test_replay_buffer_ring_and_state_round_trip():
    buf = ReplayBuffer(5, 1, 1)
    for i in range(7):
        buf.add([[i]], [[0]], [i], [[i + 1]], [False])
    assert len(buf) == 5 and buf.all()["obs"][:, 0].tolist() == [2, 3, 4, 5, 6]
    copy = ReplayBuffer(5, 1, 1)
    copy.load_state_dict(buf.state_dict())
    buf.add([[7]], [[0]], [7], [[8]], [False])
    copy.add([[7]], [[0]], [7], [[8]], [False])
    assert copy.all()["obs"][:, 0].tolist() == buf.all()["obs"][:, 0].tolist() == [3, 4, 5, 6, 7]


@pytest.mark.slow  # SAC learning to a threshold: 2-4 s
def test_sac_learns_a_one_step_task():
    """Reward -(a - 0.5)^2, every step terminal: the best action is 0.5."""
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(0)
    sac = SAC(1, 1, hidden=32, lr=3e-3, generator=torch.Generator().manual_seed(1))
    for _ in range(600):
        obs = torch.rand(64, 1, generator=g)
        act = torch.rand(64, 1, generator=g) * 2 - 1
        batch = {"obs": obs, "act": act, "reward": -(act[:, 0] - 0.5) ** 2,
                 "next_obs": obs, "terminal": torch.ones(64)}
        sac.update(batch, g)
    mean = sac.actor.mean_action(torch.rand(32, 1, generator=g))
    assert float((mean - 0.5).abs().max().detach()) < 0.15


def test_termination_function_agrees_with_the_world():
    config = MBPOConfig(**TINY, maze_map=CORRIDOR)
    world = RobotWorld(config, np.random.SeedSequence(0))
    rng, lane = np.random.default_rng(0), np.arange(1)
    x = world.reset(lane)
    assert not world.is_terminal(x)[0]
    hits = 0
    for _ in range(2000):
        x, _, terminated = world.step(lane, x, rng.uniform(-1, 1, (1, 2)) + [0.3, 0.0], rng)
        assert world.is_terminal(x)[0] == terminated[0]
        if terminated[0]:
            hits += 1
            x = world.reset(lane)
    assert hits > 0


def test_config_checks_and_rollout_schedule():
    config = MBPOConfig(rollout_min_length=1, rollout_max_length=5, rollout_min_epoch=1,
                        rollout_max_epoch=3, epoch_length=1000)
    assert [config.rollout_length(s) for s in (0, 1000, 2000, 3000, 9000)] == [1, 1, 3, 5, 5]
    with pytest.raises(ValueError, match="n_elites"):
        MBPOConfig(ensemble_size=3, n_elites=5)
    with pytest.raises(ValueError, match="real_ratio"):
        MBPOConfig(real_ratio=1.5)
    with pytest.raises(ValueError, match="unknown"):
        MBPOConfig.from_dict({"no_such_setting": 1})


@pytest.mark.slow
def test_quick_mbpo_run_learns_the_corridor(tmp_path):
    config = MBPOConfig(**{**TINY, "total_steps": 600, "updates_per_step": 2, "maze_map": CORRIDOR,
                           "max_episode_steps": 40, "eval_every": 150})
    result = train(config, seed=0, out_dir=tmp_path, progress=False)
    rows = result["rows"]
    assert rows[0]["eval_success"] == 0.0  # the untrained policy does not get there
    assert rows[-1]["eval_success"] == 1.0
    assert rows[-1]["eval_steps"] < 20
    # the model was fitted and hypothetical experience was made and used
    assert rows[-1]["model_fits"] >= 5 and rows[-1]["model_buffer"] > 1000
    lines = (tmp_path / "metrics.csv").read_text().splitlines()
    assert len(lines) == 1 + len(rows) and lines[0].startswith("step,")




@pytest.mark.slow
def test_a_killed_run_resumes_without_losing_a_transition(tmp_path):
    settings = {**TINY, "total_steps": 350}
    whole = train(MBPOConfig(**settings), seed=3, out_dir=tmp_path / "whole", progress=False)
    killed = run_killed("dyna_robot.mbpo", "MBPOConfig", settings, tmp_path / "cut", seed=3)
    assert killed.returncode == -9, killed.stderr
    saved = Checkpoint(tmp_path / "cut" / "checkpoint.pt").load()
    assert 0 < saved["learner"]["real_steps"] < settings["total_steps"]  # it died midway
    resumed = train(MBPOConfig(**settings), seed=3, out_dir=tmp_path / "cut", resume=True,
                    progress=False)
    a = Checkpoint(tmp_path / "whole" / "checkpoint.pt").load()["learner"]
    b = Checkpoint(tmp_path / "cut" / "checkpoint.pt").load()["learner"]
    assert a["real_steps"] == b["real_steps"] == settings["total_steps"]
    assert len(b["real"]["obs"]) == settings["total_steps"]  # every real step, once
    for field in ("obs", "act", "reward", "next_obs", "terminal"):
        np.testing.assert_array_equal(a["real"][field], b["real"][field])
    assert [r["step"] for r in resumed["rows"]] == [r["step"] for r in whole["rows"]]
    lines = (tmp_path / "cut" / "metrics.csv").read_text().splitlines()
    assert len(lines) == 1 + len(whole["rows"])  # no row doubled by the rerun


def test_a_checkpoint_of_another_run_is_refused(tmp_path):
    train(MBPOConfig(**{**TINY, "total_steps": 120}), seed=0, out_dir=tmp_path, progress=False)
    with pytest.raises(ValueError, match="another run"):
        train(MBPOConfig(**{**TINY, "total_steps": 120}), seed=1, out_dir=tmp_path, resume=True,
              progress=False)


def test_a_non_finite_loss_stops_the_run_and_keeps_the_last_good_checkpoint(tmp_path, monkeypatch):
    original = RobotWorld.step

    def corrupted(self, lanes, x, a, rng):
        x_next, r, terminated = original(self, lanes, x, a, rng)
        if self._total_steps_for_test() >= 150:
            r = np.array([np.nan])
        return x_next, r, terminated

    counter = {"n": 0}

    def total(self):
        counter["n"] += 1
        return counter["n"]

    monkeypatch.setattr(RobotWorld, "step", corrupted)
    monkeypatch.setattr(RobotWorld, "_total_steps_for_test", total, raising=False)
    with pytest.raises(NonFiniteError, match="checkpoint is kept"):
        train(MBPOConfig(**TINY), seed=0, out_dir=tmp_path, progress=False)
    saved = Checkpoint(tmp_path / "checkpoint.pt").load()
    assert saved["learner"]["real_steps"] < 150  # written before anything went wrong
    for value in saved["learner"]["sac"].values():
        assert torch.isfinite(value).all()


@pytest.mark.parametrize("task", [dict(action_noise=0.0),
                                  dict(env_id="Pendulum-v1", termination="none"),
                                  dict(env_id="InvertedPendulum-v5", termination="pole_angle")])
def test_the_simulator_model_answers_as_the_world_does(task):
    """Put in the state an observation describes, the task's simulator steps as the real
    one does: the maze, Pendulum and InvertedPendulum (the simulator as a perfect model)."""
    config = MBPOConfig(**task)
    env = config.make_env()
    obs, _ = env.reset(seed=0)
    obs_dim, act_dim = config.dimensions()
    model = SimulatorModel(config, spawn_streams(0, STREAMS), ReplayBuffer(10, obs_dim, act_dim),
                           None, rollout_batch=4)
    rng = np.random.default_rng(0)
    for _ in range(60):
        a = rng.uniform(-1, 1, act_dim) * (0.2 if "InvertedPendulum" in str(task) else 1.0)
        real_next, real_r, _, _, _ = env.step(a)
        r, x_next, known = model.predict(None, obs[None].astype(float), a[None], None)
        np.testing.assert_allclose(x_next[0], real_next, atol=1e-5)
        assert r[0] == pytest.approx(real_r, abs=1e-5) and known.all()
        obs = real_next

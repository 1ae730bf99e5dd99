"""Where a policy's failed trials end (the collapse after success): ``analysis.failures`` replays the
spread evaluation starts and reports where the failed ones stop."""

import json

import numpy as np
import pytest

from dyna_robot.mbpo import MBPOConfig
from dyna_robot.analysis.failures import failure_summary, run_failures, trials_end
from dyna_robot.robot.parts import EvaluatedPolicy
from dyna_robot.robot.evaluation_protocol import ROBOT_PROTOCOL
from dyna_robot.worlds.maze import dyna_maze, spread_cells


class AlwaysUp(EvaluatedPolicy):
    """A policy that pushes up (towards row 0) whatever it sees; sampled: the same, so the
    two replays agree."""

    def new_trial(self):
        pass

    def mean_action(self, obs):
        return np.tile([0.0, -1.0], (len(obs), 1))

    def act(self, lanes, x):
        return self.mean_action(x)


def config(**kw):
    return MBPOConfig(**{**ROBOT_PROTOCOL, "eval_episodes": 8, "max_episode_steps": 60, **kw})


def test_a_policy_that_pushes_up_fails_against_the_top_wall_unless_it_starts_below_g():
    trials = trials_end(AlwaysUp(), config(), seed=0)
    assert len(trials) == 8
    for t in trials:
        if t["success"]:
            assert t["start"][1] == 8  # G's column: straight up is the way in
        else:
            assert t["end_cell"][0] <= t["start"][0]  # it went up, then a wall stopped it
            assert t["bumped_at_end"] > 0.5 and t["end_push"] == pytest.approx(1.0)
    assert not all(t["success"] for t in trials)


def test_the_summary_finds_the_common_end_and_compares_mean_and_sampled_actions():
    run = run_failures(AlwaysUp(), config(), seed=0)
    assert run["success_mean_action"] == run["success_sampled"] < 1.0
    assert run["failed"] == round(8 * (1 - run["success_mean_action"]))
    assert 0 < run["failed_common_end"]["share"] <= 1.0
    assert run["failed_near_g"] == 0.0  # pushing up never leaves a failed trial next to G


def test_no_failures_gives_no_end_measures():
    done = [{"success": True, "end_cell": [0, 8], "end_distance": 0.0, "end_speed": 0.5,
             "end_push": 1.0, "bumped_at_end": 0.0, "start_q": None, "end_q": None,
             "staying_return": 0.0}]
    out = failure_summary(done, done)
    assert out["failed"] == 0 and out["failed_common_end"] is None and out["failed_end_distance"] is None


def test_the_replay_needs_the_spread_starts():
    with pytest.raises(ValueError, match="spread"):
        trials_end(AlwaysUp(), config(eval_starts="train"), seed=0)


class AlwaysUpWithCritic(AlwaysUp):
    """``AlwaysUp`` with twin critics as SAC's: the smaller of sum(s) + sum(a), sum(s) - sum(a)."""

    def action_value(self, obs, action=None):
        action = self.mean_action(np.asarray(obs)[None])[0] if action is None else action
        return min(np.sum(obs) + np.sum(action), np.sum(obs) - np.sum(action))


def test_sacs_action_value_is_the_smaller_twin_and_a_policy_without_a_critic_has_none():
    import torch

    from dyna_robot.mbpo.sac_learner import SACLearner
    from dyna_robot.robot.driver import STREAMS
    from dyna_robot.robot.replay import ReplayBuffer
    from dyna_robot.seeding import spawn_streams

    assert AlwaysUp().action_value(np.ones(4), np.ones(2)) is None
    assert AlwaysUp().state_value() is None
    # model-free SAC (no model buffer to allocate: it has no hypothetical experience to keep)
    learner = SACLearner(MBPOConfig(sac_hidden=8, use_model=False), 4, 2, spawn_streams(0, STREAMS),
                         ReplayBuffer(10, 4, 2), is_terminal=lambda x: np.zeros(len(x), dtype=bool))
    assert learner.model_buffer is None
    obs, action = np.array([0.1, 0.2, 0.3, 0.4]), np.array([0.5, -0.5])
    with torch.no_grad():
        twins = learner.sac.q_values(learner.sac.critic, torch.tensor(obs[None], dtype=torch.float32),
                                     torch.tensor(action[None], dtype=torch.float32))
    assert twins.shape[0] == 2 and float(twins[0]) != float(twins[1])
    assert learner.action_value(obs, action) == pytest.approx(float(twins.min()))
    mean = learner.mean_action(obs[None])[0]
    assert learner.action_value(obs) == pytest.approx(learner.action_value(obs, mean))  # None: the mean action


def test_the_replay_reports_the_critic_at_the_failed_ends_and_what_staying_returns():
    learner = AlwaysUpWithCritic()
    run = run_failures(learner, config(), seed=0)
    assert run["failed_end_q"] is not None and run["failed_staying_return"] < 0  # it bumps: reward < 0
    plain = run_failures(AlwaysUp(), config(), seed=0)
    assert plain["failed_end_q"] is None and plain["succeeded_start_q"] is None


@pytest.mark.slow  # two robot runs, with and without the trial log: 3-5 s
def test_log_trials_keeps_each_evaluations_trials_and_changes_no_number(tmp_path):
    from dyna_robot.mbpo import train

    settings = dict(ROBOT_PROTOCOL, eval_episodes=6, total_steps=300, init_steps=100, use_model=False,
                    updates_per_step=1, sac_hidden=32, sac_batch_size=32, eval_every=100, max_episode_steps=50,
                    checkpoint_every=0)
    plain = train(MBPOConfig(**settings), seed=4, out_dir=tmp_path / "plain", progress=False)["rows"]
    logged = train(MBPOConfig(**settings, log_trials=True), seed=4, out_dir=tmp_path / "logged",
                   progress=False)["rows"]
    timing = ("wall_s", "cpu_s")
    untimed = lambda rows: json.dumps([{k: v for k, v in r.items() if k not in timing} for r in rows])  # noqa: E731
    assert untimed(plain) == untimed(logged)  # (as JSON: NaN equals NaN)
    assert not (tmp_path / "plain" / "trials.jsonl").exists()
    lines = [json.loads(line) for line in (tmp_path / "logged" / "trials.jsonl").read_text().splitlines()]
    assert [line["step"] for line in lines] == [r["step"] for r in logged]
    for line, row in zip(lines, logged):
        trials = line["trials"]
        assert len(trials) == 6 and {t["start"][0] * 9 + t["start"][1] for t in trials} == {
            r * 9 + c for r, c in spread_cells(dyna_maze(), 6)}
        assert np.mean([t["success"] for t in trials]) == row["eval_success"]
        assert np.mean([t["steps"] for t in trials]) == row["eval_steps"]
        assert all(t["end_q"] is not None and t["start_q"] is not None for t in trials)  # SAC has a critic
        assert all((t["end_distance"] == 0) == bool(t["success"]) for t in trials)


def test_the_best_return_is_the_goal_plus_the_shaping_still_to_come():
    from dyna_robot.robot.trial_record import best_return
    from dyna_robot.worlds.robot_env import RobotMazeEnv

    def at(cell, **kw):
        env = RobotMazeEnv(**kw)
        env.reset(seed=0, options={"cell": cell})
        return best_return(env.world)

    below_g, far = at((1, 8), shaping="smooth", gamma=1.0), at((5, 0), shaping="smooth", gamma=1.0)
    assert 1.5 < below_g < 2.5 and far > below_g + 8  # one cell from G, and 14 moves away
    assert at((1, 8), shaping=False) == 1.0  # the goal's reward alone
    assert np.isnan(at((1, 8), shaping="smooth", gamma=0.99))  # discounted shaping: no such bound


class WithStateValue(AlwaysUp):
    """A learner with Dreamer's ``state_value``: it answers the number of trials begun."""

    def __init__(self):
        self.trials, self.asked = 0, []

    def new_trial(self):
        self.trials += 1

    def state_value(self):
        self.asked.append(self.trials)
        return float(self.trials)


def test_each_trial_keeps_its_discounted_return_and_the_critics_value_of_its_start():
    from dyna_robot.robot.trials import play_one_by_one

    cfg = config(gamma=0.9)
    seeds, starts = [11, 12, 13], [{"cell": (5, 0)}, {"cell": (1, 8)}, {"cell": (3, 3)}]
    learner = WithStateValue()
    trials = play_one_by_one(learner, cfg, seeds, starts, details=True)
    assert learner.asked == [1, 2, 3]  # once per trial, after its first action
    assert [t["start_value"] for t in trials] == [1.0, 2.0, 3.0]
    # the discounted return: the trial's rewards weighted by gamma^t, replayed here by
    # hand (the policy has no memory, so the same seed and start give the same trial)
    for seed, start, trial in zip(seeds, starts, trials):
        env = cfg.make_env()
        env.reset(seed=seed, options=start)
        rewards, ended = [], False
        while not ended and len(rewards) < cfg.max_episode_steps:
            _, reward, terminated, truncated, _ = env.step(np.array([0.0, -1.0]))
            rewards.append(reward)
            ended = terminated or truncated
        assert trial["steps"] == len(rewards) and trial["return"] == pytest.approx(sum(rewards))
        assert trial["discounted_return"] == pytest.approx(sum(0.9 ** t * r for t, r in enumerate(rewards)))
    assert play_one_by_one(AlwaysUp(), cfg, seeds, starts, details=True)[0]["start_value"] is None


class WithCritics(AlwaysUp):
    """A learner with both critics, whose answers depend on what they are asked about (Q:
    the observation's and the action's sums, a quarter more when asked of the mean action;
    V: the trials begun), so a record that asked at the wrong moment, of the wrong state or
    the wrong action, reads differently."""

    def __init__(self):
        self.trials = 0

    def new_trial(self):
        self.trials += 1

    def action_value(self, obs, action=None):
        if action is None:
            return float(np.sum(obs) + 2.0 * np.sum(self.mean_action(np.asarray(obs)[None])[0]) + 0.25)
        return float(np.sum(obs) + 2.0 * np.sum(action))

    def state_value(self):
        return 0.5 * self.trials


DETAIL_KEYS = ["return", "success", "steps", "start", "end_cell", "end_distance", "end_position", "end_speed",
               "end_push", "end_action", "bumped_at_end", "start_q", "end_q", "staying_return", "start_value",
               "discounted_return", "end_best_return"]


def test_a_trials_details_are_its_record_keys_in_order_and_the_same_seed_gives_the_same_values():
    from dyna_robot.robot.trials import play_one_by_one

    cfg = config(gamma=0.9, max_episode_steps=25)
    seeds, starts = [11, 12], [{"cell": (1, 8)}, None]

    def play():
        return play_one_by_one(WithCritics(), cfg, seeds, starts, details=True)

    first, again = play(), play()
    assert [list(t) for t in first] == [DETAIL_KEYS] * 2
    assert json.dumps(first) == json.dumps(again)  # every value, NaN and None included
    below_g, elsewhere = first
    assert below_g["success"] == 1.0 and below_g["start"] == [1, 8] and below_g["end_cell"] == [0, 8]
    assert below_g["end_distance"] == 0.0 and elsewhere["start"] is None
    assert [t["start_value"] for t in first] == [0.5, 1.0]  # V asked once per trial, after new_trial
    # the critic's readings, replayed by hand (the policy has no memory): Q of the first
    # observation with the mean action, Q of the last observation with the last action,
    # and the last reward kept forever
    for seed, start, trial in zip(seeds, starts, first):
        env = cfg.make_env()
        obs, _ = env.reset(seed=seed, options=start)
        assert trial["start_q"] == pytest.approx(float(np.sum(obs)) - 2.0 + 0.25)
        for _ in range(trial["steps"]):
            obs, reward, *_ = env.step(np.array([0.0, -1.0]))
        assert trial["end_action"] == [0.0, -1.0] and trial["end_push"] == 1.0
        assert trial["end_q"] == pytest.approx(float(np.sum(obs)) - 2.0)
        assert trial["staying_return"] == pytest.approx(reward / (1.0 - 0.9))

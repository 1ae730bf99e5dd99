"""Dreamer's parts one at a time (RSSM, latents, KL balancing, two-hot, lambda-returns,
replay, config), the world model and the actor-critic alone on small problems, then
whole tiny runs: pixels end to end, checkpoint and resume after a kill, the NaN guard."""

import types

import numpy as np
import pytest
import torch

from dyna_robot.dreamer import DreamerConfig, train
from dyna_robot.dreamer.behavior import ActorCritic, lambda_returns
from dyna_robot.dreamer.distributions import (TwoHot, categorical_kl, categorical_latent,
                                              categorical_probs, gaussian_kl, kl_balance_loss,
                                              symexp, symlog, tanh_normal_log_prob)
from dyna_robot.dreamer.dyna_parts import ACT_DIM, DreamerLearner
from dyna_robot.dreamer.replay import SequenceReplay
from dyna_robot.dreamer.rssm import RSSM
from dyna_robot.dreamer.replay import random_replay
from dyna_robot.dreamer.run import COLUMNS, build
from dyna_robot.dreamer.world_model import RSSMWorldModel
from dyna_robot.dyna import run_dyna
from dyna_robot.errors import NonFiniteError
from dyna_robot.store.checkpoint import Checkpoint
from dyna_robot.loop_parts import Rollout
from dyna_robot.robot.driver import STREAMS
from dyna_robot.robot.world import RobotWorld
from dyna_robot.seeding import spawn_streams

from _killing import run_killed  # tests/_killing.py

torch.set_num_threads(1)

# a Dreamer small enough for a test: tiny networks and latents, short sequences and horizon
TINY = dict(deter=32, stoch=4, classes=4, hidden=32, layers=1, cnn_depth=4, image_size=16,
            batch_size=4, seq_len=8, horizon=5, imagine_starts=16, reward_bins=41)
# a tiny whole run: 50 random steps, then one update per step; trials of 50 steps
TINY_RUN = dict(TINY, total_steps=300, init_steps=50, max_episode_steps=50, eval_every=100,
                eval_episodes=1, checkpoint_every=100)


def make_rssm(latent: str, embed: int = 6, seed: int = 0) -> RSSM:
    return RSSM(ACT_DIM, embed, deter=8, stoch=3, classes=4, hidden=16, latent=latent,
                generator=torch.Generator().manual_seed(seed))


def random_sequence(seed: int, batch: int = 2, length: int = 6, embed: int = 6):
    g = torch.Generator().manual_seed(seed)
    return (torch.randn(batch, length, embed, generator=g),
            torch.rand(batch, length, ACT_DIM, generator=g) * 2 - 1,
            torch.zeros(batch, length))


# -- 1. the RSSM's steps ---------------------------------------------------------------------

@pytest.mark.parametrize("latent, head", [("categorical", 3 * 4), ("gaussian", 2 * 3)])
def test_rssm_step_and_observe_shapes(latent, head):
    """obs_step, img_step and observe give features and head outputs of the right shapes, both latents."""
    rssm = make_rssm(latent)
    stoch_dim = 12 if latent == "categorical" else 3
    assert rssm.feature_dim == 8 + stoch_dim
    g = torch.Generator().manual_seed(1)
    state = rssm.initial((5,))
    assert state.shape == (5, 8 + stoch_dim) and not state.any()
    embed = torch.randn(5, 6, generator=g)
    action = torch.rand(5, ACT_DIM, generator=g)
    feature, post, prior = rssm.obs_step(state, action, embed, g)
    assert feature.shape == (5, 8 + stoch_dim) and post.shape == prior.shape == (5, head)
    imagined, prior2 = rssm.img_step(feature, action, g)
    assert imagined.shape == (5, 8 + stoch_dim) and prior2.shape == (5, head)
    # extra leading axes pass through (imagination runs on (1, starts, F))
    imagined, _ = rssm.img_step(feature.reshape(1, 5, -1), action.reshape(1, 5, -1), g)
    assert imagined.shape == (1, 5, 8 + stoch_dim)
    embeds, actions, is_first = random_sequence(2)
    features, posts, priors = rssm.observe(embeds, actions, is_first, g)
    assert features.shape == (2, 6, 8 + stoch_dim)
    assert posts.shape == priors.shape == (2, 6, head)
    h, z = rssm.split(features)
    assert h.shape == (2, 6, 8) and z.shape == (2, 6, stoch_dim)
    if latent == "gaussian":  # a sample, not the mean
        mean, _ = posts[..., :3], posts[..., 3:]
        assert not torch.allclose(z, mean)


def test_categorical_samples_are_one_hot_with_a_straight_through_gradient():
    """Categorical samples are one-hot forward; the probabilities' gradient reaches the logits."""
    g = torch.Generator().manual_seed(0)
    logits = torch.randn(50, 3, 5, generator=g, requires_grad=True)
    z = categorical_latent(logits, 0.01, g)
    values = z.detach()
    # one ulp of slack: (one_hot + p) - p is not always exactly one_hot in float32
    near_zero, near_one = values.abs() < 1e-6, (values - 1).abs() < 1e-6
    assert (near_zero | near_one).all()
    assert (near_one.sum(-1) == 1).all()
    torch.testing.assert_close(values.sum(-1), torch.ones(50, 3))
    # samples follow the probabilities: not always the argmax
    assert (values.argmax(-1) != logits.argmax(-1)).any()
    # the mode is the argmax
    mode = categorical_latent(logits, 0.01, g, sample=False).detach()
    assert torch.equal(mode.argmax(-1), logits.argmax(-1))
    weights = torch.randn(50, 3, 5, generator=g)
    (z * weights).sum().backward()
    assert logits.grad is not None and logits.grad.abs().sum() > 0
    # the gradient is that of the probabilities: d(sum w * p)/d logits
    ref = logits.detach().clone().requires_grad_(True)
    (categorical_probs(ref, 0.01) * weights).sum().backward()
    torch.testing.assert_close(logits.grad, ref.grad)


@pytest.mark.parametrize("latent", ["categorical", "gaussian"])
def test_the_posterior_reads_the_embedding_and_the_prior_does_not(latent):
    """A new embedding changes the posterior (unlike the prior), never the prior or h."""
    rssm = make_rssm(latent)
    g = torch.Generator().manual_seed(0)
    state = torch.randn(4, rssm.feature_dim, generator=g)
    action = torch.rand(4, ACT_DIM, generator=g)
    e1, e2 = torch.randn(4, 6, generator=g), torch.randn(4, 6, generator=g)
    f1, post1, prior1 = rssm.obs_step(state, action, e1, g)
    f2, post2, prior2 = rssm.obs_step(state, action, e2, g)
    assert torch.equal(prior1, prior2)
    assert not torch.allclose(post1, post2)
    assert not torch.allclose(post1, prior1)
    assert torch.equal(rssm.split(f1)[0], rssm.split(f2)[0])  # h is the same
    _, img_prior = rssm.img_step(state, action, g)
    assert torch.equal(img_prior, prior1)  # the imagined step's prior is the observed step's


@pytest.mark.parametrize("latent", ["categorical", "gaussian"])
def test_observe_equals_a_loop_of_obs_steps(latent):
    """RSSM.observe equals a loop of obs_step (zero start, is_first resets) with the same generator."""
    rssm = make_rssm(latent)
    embeds, actions, is_first = random_sequence(3)
    is_first[:, 0] = 1
    is_first[1, 3] = 1
    features, posts, priors = rssm.observe(embeds, actions, is_first, torch.Generator().manual_seed(7))
    g = torch.Generator().manual_seed(7)
    feature = torch.zeros(2, rssm.feature_dim)
    for t in range(6):
        keep = 1.0 - is_first[:, t:t + 1]
        feature, post, prior = rssm.obs_step(feature * keep, actions[:, t] * keep, embeds[:, t], g)
        torch.testing.assert_close(features[:, t], feature, rtol=0, atol=0)
        torch.testing.assert_close(posts[:, t], post, rtol=0, atol=0)
        torch.testing.assert_close(priors[:, t], prior, rtol=0, atol=0)


# -- 2. the action before an observation; is_first resets ------------------------------------

@pytest.mark.parametrize("latent", ["categorical", "gaussian"])
def test_is_first_restarts_the_state_and_ignores_the_action_before_it(latent):
    """is_first at k: features from k equal a fresh start at k, h_k = GRU(0, [0, 0]), actions[:, k] ignored."""
    rssm = make_rssm(latent)
    k = 3
    embeds, actions, is_first = random_sequence(4)
    is_first[:, k] = 1
    full, full_post, _ = rssm.observe(embeds, actions, is_first, torch.Generator().manual_seed(5))
    # the generator as it stands when `observe` reaches step k (obs_step draws once per step)
    g = torch.Generator().manual_seed(5)
    feature = torch.zeros(2, rssm.feature_dim)
    for t in range(k):
        feature, _, _ = rssm.obs_step(feature, actions[:, t], embeds[:, t], g)
    fresh_g = torch.Generator().set_state(g.get_state())
    starts = torch.zeros(2, 6 - k)
    starts[:, 0] = 1  # the same episode, observed from its first step
    fresh, fresh_post, _ = rssm.observe(embeds[:, k:], actions[:, k:], starts, fresh_g)
    torch.testing.assert_close(full[:, k:], fresh, rtol=0, atol=0)
    torch.testing.assert_close(full_post[:, k:], fresh_post, rtol=0, atol=0)
    # the deterministic part at k is the GRU's step from the zero state and zero action
    h_from_zero = rssm._deter(torch.zeros(2, rssm.feature_dim), torch.zeros(2, ACT_DIM))
    torch.testing.assert_close(rssm.split(full[:, k])[0], h_from_zero)
    # ... and not what the previous state would have given
    h_carried = rssm._deter(full[:, k - 1], actions[:, k])
    assert not torch.allclose(h_carried, h_from_zero)
    # the action "before" a first step belongs to no transition: changing it changes nothing
    other = actions.clone()
    other[:, k] = -other[:, k] + 0.7
    again, _, _ = rssm.observe(embeds, other, is_first, torch.Generator().manual_seed(5))
    torch.testing.assert_close(again, full, rtol=0, atol=0)


@pytest.mark.parametrize("latent", ["categorical", "gaussian"])
def test_the_action_at_t_leads_to_observation_t(latent):
    """Changing actions[:, t] (t not first) changes the state at t and nothing before t."""
    rssm = make_rssm(latent)
    embeds, actions, is_first = random_sequence(6)
    is_first[:, 0] = 1
    t = 3
    base, _, _ = rssm.observe(embeds, actions, is_first, torch.Generator().manual_seed(2))
    other = actions.clone()
    other[:, t] = -other[:, t]
    changed, _, _ = rssm.observe(embeds, other, is_first, torch.Generator().manual_seed(2))
    torch.testing.assert_close(changed[:, :t], base[:, :t], rtol=0, atol=0)
    h_base, h_changed = rssm.split(base[:, t])[0], rssm.split(changed[:, t])[0]
    assert (h_base - h_changed).abs().max() > 1e-4


def test_the_loop_stores_each_action_with_the_observation_it_led_to():
    """Via run_dyna: replay holds is_first obs with zero action, then each transition's (a, r, o', terminal)."""
    config = DreamerConfig(**{**TINY, "total_steps": 200, "init_steps": 10_000,
                              "maze_map": "SG\n"})
    agent = build(config, spawn_streams(0, STREAMS))
    world, model, learner = agent.world, agent.model, agent.learner
    transitions = []
    step = world.step

    def recording(lanes, x, a, rng):
        x_next, r, terminated = step(lanes, x, a, rng)
        transitions[-1].append((x.copy(), a.copy(), r.copy(), x_next.copy(), terminated.copy()))
        return x_next, r, terminated

    world.step = recording
    rng = np.random.default_rng(0)
    for _ in range(6):
        transitions.append([])
        learner.new_trial()
        run_dyna(world, model, learner, n_trials=1, rng=rng, n_hypothetical=1,
                 max_steps_per_trial=20, skip_idle_planning=False, rollout_length=config.horizon)
    replay = model.replay
    assert len(replay) == sum(len(trial) + 1 for trial in transitions)
    assert model.world_model.updates == 0  # still collecting at random: nothing trained
    i = 0
    ended_at_goal = 0
    for trial in transitions:
        first_obs = trial[0][0][0]
        assert replay.is_first[i] and not replay.is_terminal[i]
        np.testing.assert_array_equal(replay.obs[i], first_obs.astype(np.float32))
        assert not replay.action[i].any() and replay.reward[i] == 0
        for j, (x, a, r, x_next, terminated) in enumerate(trial):
            if j > 0:  # each transition starts where the previous one arrived
                np.testing.assert_array_equal(x, trial[j - 1][3])
            s = i + 1 + j
            assert not replay.is_first[s]
            np.testing.assert_array_equal(replay.action[s], a[0].astype(np.float32))
            np.testing.assert_array_equal(replay.obs[s], x_next[0].astype(np.float32))
            assert replay.reward[s] == np.float32(r[0])
            assert replay.is_terminal[s] == terminated[0]
        ended_at_goal += int(trial[-1][4][0])
        i += len(trial) + 1
    assert ended_at_goal > 0  # some trial reached G, so is_terminal was tested both ways
    assert replay.is_terminal[:len(replay)].sum() == ended_at_goal
    assert (np.abs(replay.action[:len(replay)]).sum(1) > 0).sum() == len(replay) - len(transitions)


# -- 3. KL balancing and free bits ------------------------------------------------------------

def _np_probs(logits, unimix):
    e = np.exp(logits - logits.max(-1, keepdims=True))
    p = e / e.sum(-1, keepdims=True)
    return (1 - unimix) * p + unimix / logits.shape[-1]


def test_kl_balance_loss_on_a_hand_computed_categorical_case():
    """categorical_kl and kl_balance_loss equal numpy hand values; KL(p || p) = 0."""
    post = np.array([[[0.0, 1.0, 2.0], [3.0, 0.0, -1.0]]])  # 1 x 2 latents x 3 classes
    prior = np.array([[[1.0, 0.0, 0.0], [0.0, 0.5, 0.0]]])
    p, q = _np_probs(post, 0.01), _np_probs(prior, 0.01)
    kl_hand = float((p * np.log(p / q)).sum())
    kl = lambda a, b: categorical_kl(a, b, 0.01)  # noqa: E731
    post_t, prior_t = torch.tensor(post), torch.tensor(prior)
    assert float(kl(post_t, prior_t)) == pytest.approx(kl_hand, rel=1e-9)
    assert kl_hand > 0.3  # a case where free bits of 0.1 do not bind
    loss, value = kl_balance_loss(kl, post_t, prior_t, free=0.1, dyn_scale=0.5, rep_scale=0.1)
    assert float(loss) == pytest.approx(0.5 * kl_hand + 0.1 * kl_hand, rel=1e-9)
    assert float(value) == pytest.approx(kl_hand, rel=1e-9)
    # free bits above the KL: the loss is the floor
    loss, value = kl_balance_loss(kl, post_t, prior_t, free=5.0, dyn_scale=0.5, rep_scale=0.1)
    assert float(loss) == pytest.approx(0.6 * 5.0) and float(value) == pytest.approx(kl_hand)
    # KL(p || p) = 0
    assert float(kl(post_t, post_t)) == pytest.approx(0.0, abs=1e-12)


def test_gaussian_kl_on_a_hand_computed_case():
    """gaussian_kl equals the closed form (and Monte Carlo) with std softplus + 0.1; KL(p || p) = 0."""
    p_out = np.array([0.3, -1.0, 0.5, -2.0])  # means (0.3, -1), raw stds (0.5, -2)
    q_out = np.array([-0.2, 0.4, 1.5, 0.0])
    softplus = lambda x: np.log1p(np.exp(x))  # noqa: E731
    pm, ps = p_out[:2], softplus(p_out[2:]) + 0.1
    qm, qs = q_out[:2], softplus(q_out[2:]) + 0.1
    hand = float((np.log(qs / ps) + (ps ** 2 + (pm - qm) ** 2) / (2 * qs ** 2) - 0.5).sum())
    got = gaussian_kl(torch.tensor(p_out), torch.tensor(q_out))
    assert float(got) == pytest.approx(hand, rel=1e-9)
    assert float(gaussian_kl(torch.tensor(p_out), torch.tensor(p_out))) == pytest.approx(0.0, abs=1e-12)
    # a check of the closed form itself, by Monte Carlo
    rng = np.random.default_rng(0)
    x = pm + ps * rng.standard_normal((200_000, 2))
    log_p = -0.5 * ((x - pm) / ps) ** 2 - np.log(ps)
    log_q = -0.5 * ((x - qm) / qs) ** 2 - np.log(qs)
    assert (log_p - log_q).sum(1).mean() == pytest.approx(hand, rel=0.02)


@pytest.mark.parametrize("latent", ["categorical", "gaussian"])
def test_the_dynamics_term_trains_the_prior_and_the_representation_term_the_posterior(latent):
    """The dyn term's gradient reaches only the prior, the rep term's only the posterior; free bits stop both."""
    g = torch.Generator().manual_seed(0)
    if latent == "categorical":
        shape = (3, 2, 4)
        kl = lambda a, b: categorical_kl(a, b, 0.01)  # noqa: E731
    else:
        shape = (3, 4)
        kl = gaussian_kl
    post_init, prior_init = torch.randn(shape, generator=g), torch.randn(shape, generator=g)

    def grads(free, dyn, rep):
        post, prior = post_init.clone().requires_grad_(True), prior_init.clone().requires_grad_(True)
        loss, _ = kl_balance_loss(kl, post, prior, free=free, dyn_scale=dyn, rep_scale=rep)
        loss.sum().backward()
        return post.grad, prior.grad

    assert float(kl(post_init, prior_init).min()) > 0.05
    post_g, prior_g = grads(0.0, 1.0, 0.0)
    assert post_g.abs().max() == 0 and prior_g.abs().max() > 0
    post_g, prior_g = grads(0.0, 0.0, 1.0)
    assert post_g.abs().max() > 0 and prior_g.abs().max() == 0
    # together (scales 1 and 1, no free bits) each side gets exactly the KL's own gradient
    post_both, prior_both = grads(0.0, 1.0, 1.0)
    post_full, prior_full = post_init.clone().requires_grad_(True), prior_init.clone().requires_grad_(True)
    kl(post_full, prior_full).sum().backward()
    torch.testing.assert_close(post_both, post_full.grad)
    torch.testing.assert_close(prior_both, prior_full.grad)
    # free bits above every KL: no gradient reaches either side
    post_g, prior_g = grads(float(kl(post_init, prior_init).max()) + 1.0, 0.5, 0.1)
    assert post_g.abs().max() == 0 and prior_g.abs().max() == 0


# -- 4. symlog and two-hot --------------------------------------------------------------------

def test_symlog_and_symexp_are_inverse():
    """symlog and symexp are inverse odd functions, symlog = log1p for x > 0."""
    x = torch.tensor([-1e6, -55.5, -1.0, -1e-4, 0.0, 1e-7, 0.3, 2.0, 1e3, 1e8], dtype=torch.float64)
    torch.testing.assert_close(symexp(symlog(x)), x, rtol=1e-12, atol=0)
    y = torch.linspace(-15, 15, 61, dtype=torch.float64)
    torch.testing.assert_close(symlog(symexp(y)), y, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(symlog(-x), -symlog(x))
    assert float(symlog(torch.tensor(3.0, dtype=torch.float64))) == pytest.approx(np.log(4.0))


def test_two_hot_round_trip_on_two_adjacent_bins():
    """Two-hot weights sum to 1 on two adjacent bins around symlog(x) and decode back to x (1e-4 rel)."""
    twohot = TwoHot(255)
    x = torch.tensor([-1e6, -1234.5, -7.7, -1.0, -0.3, -1e-3, 0.0, 1e-6, 1e-3, 0.5, 1.0, 3.14,
                      99.0, 1e4, 1e6, 4e8], dtype=torch.float64)
    weights = twohot.encode(x)
    assert weights.shape == (len(x), 255) and (weights >= 0).all()
    torch.testing.assert_close(weights.sum(-1), torch.ones(len(x), dtype=torch.float64))
    grid = twohot.grid(weights)
    for i, w in enumerate(weights):
        nonzero = torch.nonzero(w).flatten()
        assert 1 <= len(nonzero) <= 2
        low = int(nonzero[0])
        assert int(nonzero[-1]) - low <= 1
        y = float(symlog(x[i]))
        upper = min(low + 1, 254)
        assert float(grid[low]) - 1e-9 <= y <= float(grid[upper]) + 1e-9
    decoded = twohot.decode_weights(weights)
    # (the grid's middle bin is 0 up to rounding: 3e-16)
    np.testing.assert_allclose(decoded.numpy(), x.numpy(), rtol=1e-4, atol=1e-12)
    # in float32, small values lose their precision to the bin position's (a few 1e-6)
    x32 = x.float()
    np.testing.assert_allclose(twohot.decode_weights(twohot.encode(x32)).numpy(), x32.numpy(),
                               rtol=1e-4, atol=1e-5)
    # beyond the range: the end bins
    out = twohot.encode(torch.tensor([1e10, -1e10], dtype=torch.float64))
    assert out[0, -1] == 1 and out[1, 0] == 1
    # another bin count and range
    small = TwoHot(41, low=-5, high=5)
    xs = torch.tensor([-100.0, -0.2, 0.0, 0.7, 140.0], dtype=torch.float64)
    np.testing.assert_allclose(small.decode_weights(small.encode(xs)).numpy(), xs.numpy(), rtol=1e-4)


def test_two_hot_loss_is_smallest_at_the_target():
    """The two-hot loss has zero gradient and its smallest value at the target's logits; descent finds x."""
    twohot = TwoHot(41)
    target = torch.tensor([-3.0, 0.0, 0.25, 17.0], dtype=torch.float64)
    logits = torch.log(twohot.encode(target) + 1e-8).requires_grad_(True)
    np.testing.assert_allclose(twohot.decode(logits.detach()).numpy(), target.numpy(),
                               rtol=1e-4, atol=1e-6)
    loss = twohot.loss(logits, target)
    loss.sum().backward()
    assert logits.grad.abs().max() < 1e-6
    # among two-hot predictions, the target's own has the smallest loss
    for other in (-3.5, -2.9, -0.1, 0.05, 0.3, 16.0, 18.0):
        wrong = torch.log(twohot.encode(torch.full((4,), other, dtype=torch.float64)) + 1e-8)
        assert (twohot.loss(wrong, target) > loss.detach()).all()
    # and gradient descent from uniform logits finds the target
    learn = torch.zeros(4, 41, dtype=torch.float64, requires_grad=True)
    opt = torch.optim.Adam([learn], lr=0.3)
    for _ in range(300):
        opt.zero_grad()
        twohot.loss(learn, target).sum().backward()
        opt.step()
    np.testing.assert_allclose(twohot.decode(learn.detach()).numpy(), target.numpy(), rtol=0.02, atol=0.02)


# -- 5. lambda-returns --------------------------------------------------------------------------

def test_lambda_returns_on_a_hand_computed_three_step_example():
    """lambda_returns equals hand-computed 3-step returns: lam 0.5, an episode end, lam 1 and lam 0."""
    rewards = torch.tensor([1.0, 2.0, 3.0], dtype=torch.float64)
    values = torch.tensor([0.5, 1.0, 2.0, 4.0], dtype=torch.float64)  # V_0 .. V_3
    ones = torch.ones(3, dtype=torch.float64)
    # gamma 0.9, lam 0.5:
    #   R_3 = V_3 = 4
    #   R_2 = 3 + 0.9 (0.5 * 4 + 0.5 * 4)     = 3 + 3.6           = 6.6
    #   R_1 = 2 + 0.9 (0.5 * 2 + 0.5 * 6.6)   = 2 + 0.9 * 4.3     = 5.87
    #   R_0 = 1 + 0.9 (0.5 * 1 + 0.5 * 5.87)  = 1 + 0.9 * 3.435   = 4.0915
    got = lambda_returns(rewards, ones, values, 0.9, 0.5)
    np.testing.assert_allclose(got.numpy(), [4.0915, 5.87, 6.6], rtol=1e-12)
    # continues[1] = 0 (the step 1 -> 2 ends the episode): nothing past it counts
    #   R_2 = 6.6 (as before, unused by R_1)
    #   R_1 = 2 + 0.9 * 0 * (...)             = 2
    #   R_0 = 1 + 0.9 (0.5 * 1 + 0.5 * 2)     = 1 + 0.9 * 1.5     = 2.35
    ended = torch.tensor([1.0, 0.0, 1.0], dtype=torch.float64)
    np.testing.assert_allclose(lambda_returns(rewards, ended, values, 0.9, 0.5).numpy(),
                               [2.35, 2.0, 6.6], rtol=1e-12)
    # lam = 1: discounted rewards plus the discounted final value
    #   R_2 = 3 + 0.9 * 4 = 6.6;  R_1 = 2 + 0.9 * 6.6 = 7.94;  R_0 = 1 + 0.9 * 7.94 = 8.146
    #   (= 1 + 0.9 * 2 + 0.81 * 3 + 0.729 * 4)
    np.testing.assert_allclose(lambda_returns(rewards, ones, values, 0.9, 1.0).numpy(),
                               [8.146, 7.94, 6.6], rtol=1e-12)
    # lam = 0: one-step TD targets r_t + 0.9 V_{t+1}: 1 + 0.9, 2 + 1.8, 3 + 3.6
    np.testing.assert_allclose(lambda_returns(rewards, ones, values, 0.9, 0.0).numpy(),
                               [1.9, 3.8, 6.6], rtol=1e-12)
    # a batch axis: columns are independent
    batch = lambda_returns(torch.stack([rewards, rewards], 1), torch.stack([ones, ended], 1),
                           torch.stack([values, values], 1), 0.9, 0.5)
    np.testing.assert_allclose(batch.numpy(), [[4.0915, 2.35], [5.87, 2.0], [6.6, 6.6]], rtol=1e-12)


# -- 6. the world model alone -----------------------------------------------------------------

def _collect(config, seed: int, steps: int) -> SequenceReplay:
    """Random-policy steps of the real world (a new action every step), stored as
    DreamerModel.observe does."""
    return random_replay(config, steps, np.random.SeedSequence(seed), hold=1)


def _tensors(raw: dict) -> dict:
    return {k: torch.as_tensor(v).float() for k, v in raw.items()}


@pytest.mark.slow
def test_the_world_model_beats_copying_the_last_frame_and_the_mean_reward():
    """A briefly trained world model beats copy-last-obs open loop (k = 1..5) and mean-reward baselines."""
    # trials of 100 steps, so the random walk restarts often
    config = DreamerConfig(observation="state", max_episode_steps=100, deter=64, stoch=8,
                           classes=8, hidden=64, layers=1, batch_size=16, seq_len=16,
                           reward_bins=41, model_lr=1e-3)
    train_data, test_data = _collect(config, 0, 3000), _collect(config, 1, 600)
    model = RSSMWorldModel(config, ACT_DIM, torch.Generator().manual_seed(0))
    g, rng = torch.Generator().manual_seed(1), np.random.default_rng(2)
    first = None
    for _ in range(300):
        metrics, _ = model.train_step(_tensors(train_data.sample(16, 16, rng)), g)
        first = first or metrics
    assert metrics["model_loss"] < 0.5 * first["model_loss"]
    n = len(train_data)
    mean_reward = float(train_data.reward[:n][~train_data.is_first[:n]].mean())
    raw = test_data.sample(200, 10, np.random.default_rng(3))
    inside = ~raw["is_first"][:, 1:].any(1)  # chunks inside one episode
    assert inside.sum() > 100
    batch = _tensors({k: v[inside] for k, v in raw.items()})
    context, obs = 5, batch["obs"]
    predicted, _ = model.open_loop(batch, context, torch.Generator().manual_seed(4))
    assert predicted.shape == (len(obs), 5, 4)
    for k in range(1, 6):
        model_error = ((predicted[:, k - 1] - obs[:, context - 1 + k]) ** 2).sum(-1).mean()
        copy_error = ((obs[:, context - 1] - obs[:, context - 1 + k]) ** 2).sum(-1).mean()
        assert model_error < copy_error, (k, float(model_error), float(copy_error))
    with torch.no_grad():
        features, _, _ = model.observe(batch, torch.Generator().manual_seed(5))
        reward = model.reward(features)
    real = ~batch["is_first"].bool()
    model_mse = ((reward - batch["reward"]) ** 2)[real].mean()
    mean_mse = ((mean_reward - batch["reward"]) ** 2)[real].mean()
    assert model_mse < mean_mse, (float(model_mse), float(mean_mse))


# -- 7. the actor-critic alone ----------------------------------------------------------------

class PerfectModel:
    """A world model that is exact: s' = s + 0.1 a in the plane, features [s, 1], reward
    -|s' - (1, 1)|_1, never terminal. Just what DreamerLearner reads of a DreamerModel."""

    device = torch.device("cpu")
    last_metrics: dict = {}

    def __init__(self):
        self.world_model = types.SimpleNamespace(
            rssm=types.SimpleNamespace(feature_dim=3,
                                       initial=lambda batch, device=None: torch.zeros(tuple(batch) + (3,))),
            continuation=lambda feature: torch.ones(feature.shape[:-1]))

    def new_trial(self):
        pass

    def predict(self, x, a):
        s = x[..., :2] + 0.1 * a
        return -(s - 1.0).abs().sum(-1), torch.cat([s, torch.ones_like(s[..., :1])], -1)


@pytest.mark.slow  # several seconds: the full suite runs it
@pytest.mark.parametrize("actor_gradient", ["dynamics", "reinforce"])
def test_the_actor_critic_drives_a_perfect_model_to_its_goal(actor_gradient):
    """DreamerLearner's imagination on an exact model learns to move towards the goal (mode > 0.5)."""
    config = DreamerConfig(actor_gradient=actor_gradient, hidden=32, layers=1, horizon=15,
                           reward_bins=41, actor_lr=1e-3, critic_lr=1e-3)
    model = PerfectModel()
    learner = DreamerLearner(config, spawn_streams(0, STREAMS), model)
    torch.nn.init.zeros_(learner.behavior.actor.net[-1].weight)  # the untrained mean is 0
    start = torch.zeros(1, 64, 3)
    start[..., 2] = 1.0
    lanes = np.arange(1)

    def mode_at_zero() -> np.ndarray:
        with torch.no_grad():
            return learner.behavior.actor.mode(start[0, :1])[0].numpy()

    assert (mode_at_zero() == 0).all()
    for _ in range(200):
        x, rollout = start, Rollout()
        for _ in range(config.horizon):  # the loop's steps 3-4, as run_dyna calls them
            a = learner.act(lanes, x, hypothetical=True)
            r, x_next = model.predict(x, a)
            rollout.add(x, a, r, x_next, None)
            x = x_next
        learner.update_rollout(lanes, rollout)  # step 5, once the rollout has ended
    assert learner.updates == 200 and learner.behavior.updates == 200
    assert (mode_at_zero() > 0.5).all(), mode_at_zero()


def test_reinforce_weights_the_score_function_of_the_taken_action():
    """In reinforce mode the log-prob given to the update has the score-function gradient of the taken action."""
    config = DreamerConfig(**{**TINY, "actor_gradient": "reinforce", "total_steps": 10})
    agent = build(config, spawn_streams(0, STREAMS))
    model, learner = agent.model, agent.learner
    captured = {}
    learner.behavior.update = lambda features, log_probs, rewards, continues: captured.update(
        features=features, log_probs=log_probs) or {}
    g = torch.Generator().manual_seed(0)
    x = torch.randn(1, 8, model.world_model.rssm.feature_dim, generator=g)
    actions, rollout = [], Rollout()
    for _ in range(config.horizon):
        a = learner.act(np.arange(1), x, hypothetical=True)
        actions.append(a)
        r, x_next, _ = model.predict(np.arange(1), x, a, None)
        rollout.add(x, a, r, x_next, None)
        x = x_next
    learner.update_rollout(np.arange(1), rollout)
    assert not any(a.requires_grad for a in actions)  # the action is detached
    log_probs = captured["log_probs"]  # (H, 8)
    actor = learner.behavior.actor
    mean, std = actor.stats(captured["features"][:-1])
    reference = tanh_normal_log_prob(mean, std, torch.stack(actions)[:, 0])
    torch.testing.assert_close(log_probs, reference, rtol=1e-4, atol=1e-4)  # the same value...
    weights = torch.randn(log_probs.shape, generator=g)
    got = torch.autograd.grad((weights * log_probs).sum(), list(actor.parameters()))
    want = torch.autograd.grad((weights * reference).sum(), list(actor.parameters()))
    for a, b in zip(got, want):  # ... and the same gradient
        torch.testing.assert_close(a, b, rtol=1e-3, atol=1e-5)


@pytest.mark.parametrize("critic_target", ["slow", "v3"])
def test_the_critic_target_decides_where_the_bootstrap_comes_from(critic_target):
    """"slow": the slow critic's values bootstrap the returns; "v3": the critic's own, and
    the slow critic only pulls the critic towards itself. In neither does the actor's loss
    train the critic: with zero rewards and the regulariser off, a critic at 0 stays at 0."""
    def agent(reg):
        config = DreamerConfig(hidden=16, layers=1, reward_bins=41, critic_lr=1e-2,
                               critic_target=critic_target, slow_critic_reg=reg)
        ac = ActorCritic(5, 1, config, torch.Generator().manual_seed(0))
        with torch.no_grad():  # the slow critic says 5 everywhere, the critic 0
            ac.slow_critic[-1].weight.zero_()
            ac.slow_critic[-1].bias.copy_(torch.log(ac.twohot.encode(torch.tensor(5.0)) + 1e-9))
        return ac

    g = torch.Generator().manual_seed(1)
    features = torch.randn(6, 32, 5, generator=g).requires_grad_(True)  # as in "dynamics" mode
    log_probs, rewards, continues = torch.zeros(5, 32), torch.zeros(5, 32), torch.ones(5, 32)
    ac = agent(reg=1.0)
    bootstrap = ac.update(features, log_probs, rewards, continues)["imagined_value"]
    assert bootstrap == pytest.approx(5.0 if critic_target == "slow" else 0.0, abs=0.2)
    ac = agent(reg=0.0)
    for _ in range(30):
        ac.update(features, log_probs, rewards, continues)
    value = float(ac.value(features[0].detach()).mean().detach())
    if critic_target == "v3":  # its own zeros bootstrap zero returns: nothing moves it
        assert abs(value) < 0.05, value
    else:  # the slow critic's 5 does
        assert value > 1.0, value
    ac = agent(reg=1.0)
    for _ in range(30):
        ac.update(features, log_probs, rewards, continues)
    assert float(ac.value(features[0].detach()).mean().detach()) > 1.0  # towards the slow critic


# -- seeds fix the networks -------------------------------------------------------------------

def test_the_init_generator_fixes_every_weight():
    """Networks built from the same init generator are identical whatever the global torch RNG state."""
    config = DreamerConfig(**TINY)
    torch.manual_seed(0)
    a = RSSMWorldModel(config, ACT_DIM, torch.Generator().manual_seed(0)).state_dict()
    torch.manual_seed(1)
    b = RSSMWorldModel(config, ACT_DIM, torch.Generator().manual_seed(0)).state_dict()
    differ = [name for name in a if not torch.equal(a[name], b[name])]
    assert differ == [], f"weights not drawn from the init generator: {differ}"
    torch.manual_seed(0)
    a = ActorCritic(10, ACT_DIM, config, torch.Generator().manual_seed(0)).state_dict()
    torch.manual_seed(1)
    b = ActorCritic(10, ACT_DIM, config, torch.Generator().manual_seed(0)).state_dict()
    assert all(torch.equal(a[name], b[name]) for name in a)


# -- 8. checkpoint and resume -----------------------------------------------------------------



def _same_rows(a: list, b: list) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.keys() == y.keys()
        for key in x:
            if key not in ("wall_s", "cpu_s"):
                np.testing.assert_equal(x[key], y[key], err_msg=key)


@pytest.mark.slow
def test_a_killed_run_resumes_to_the_uninterrupted_run(tmp_path):
    """A run SIGKILLed after its 2nd checkpoint and resumed equals the uninterrupted run (replay, nets, rows)."""
    settings = TINY_RUN
    torch.manual_seed(0)  # the global generator differs from the resumed run's below
    whole = train(DreamerConfig(**settings), seed=3, out_dir=tmp_path / "whole", progress=False)
    killed = run_killed("dyna_robot.dreamer", "DreamerConfig", settings, tmp_path / "cut", seed=3)
    assert killed.returncode == -9, killed.stderr
    saved = Checkpoint(tmp_path / "cut" / "checkpoint.pt").load()
    assert saved["learner"]["real_steps"] == 200  # died midway, at the second checkpoint
    torch.manual_seed(12345)  # the resumed run's weights come from the checkpoint, not from this
    resumed = train(DreamerConfig(**settings), seed=3, out_dir=tmp_path / "cut", resume=True,
                    progress=False)
    a = Checkpoint(tmp_path / "whole" / "checkpoint.pt").load()
    b = Checkpoint(tmp_path / "cut" / "checkpoint.pt").load()
    assert a["learner"]["real_steps"] == b["learner"]["real_steps"] == settings["total_steps"]
    ra, rb = a["model"]["replay"], b["model"]["replay"]
    trials = a["loop"]["trials"]
    assert ra["size"] == rb["size"] == settings["total_steps"] + trials  # every step, once
    for field in ("obs", "action", "reward", "is_first", "is_terminal"):
        np.testing.assert_array_equal(ra[field], rb[field], err_msg=field)
    assert ra["is_first"].sum() == trials
    for name, value in a["model"]["world_model"].items():
        assert torch.equal(value, b["model"]["world_model"][name]), name
    for name, value in a["learner"]["behavior"].items():
        assert torch.equal(value, b["learner"]["behavior"][name]), name
    assert a["model"]["model_updates"] == settings["total_steps"] - settings["init_steps"] + 1
    _same_rows(resumed["rows"], whole["rows"])
    assert np.isfinite(whole["rows"][-1]["model_loss"])
    lines = (tmp_path / "cut" / "metrics.csv").read_text().splitlines()
    assert len(lines) == 1 + len(whole["rows"])  # no row doubled by the rerun


# -- 9. a run from pixels, and the NaN guard --------------------------------------------------

@pytest.mark.slow  # a Dreamer run from pixels: 2-4 s
def test_a_quick_run_from_pixels_writes_finite_metrics(tmp_path):
    """A tiny pixel run trains end to end and writes metrics.csv with finite losses."""
    config = DreamerConfig(**{**TINY_RUN, "observation": "pixels", "total_steps": 100,
                              "eval_every": 50})
    result = train(config, seed=0, out_dir=tmp_path, progress=False)
    rows = result["rows"]
    assert [r["step"] for r in rows] == [0, 50, 100]
    last = rows[-1]
    assert last["model_updates"] == 51 and last["updates"] == 51
    for name in COLUMNS[1:]:
        assert np.isfinite(last[name]), name
    assert last["recon_loss"] > 0 and last["return_scale"] >= 1.0
    lines = (tmp_path / "metrics.csv").read_text().splitlines()
    assert len(lines) == 1 + len(rows)
    assert lines[0].split(",")[-len(COLUMNS):] == list(COLUMNS)
    replay = Checkpoint(tmp_path / "checkpoint.pt").load()["model"]["replay"]
    assert replay["obs"].dtype == np.uint8 and replay["obs"].shape[1:] == (16, 16, 3)
    assert replay["obs"].std() > 0  # the frames show something


def test_a_non_finite_loss_stops_the_run_naming_the_step(tmp_path, monkeypatch):
    """A NaN world-model loss raises NonFiniteError naming the real step and keeps the last checkpoint."""
    original = RSSMWorldModel.loss
    calls = {"n": 0}

    def poisoned(self, batch, generator):
        loss, metrics, features = original(self, batch, generator)
        calls["n"] += 1
        if calls["n"] >= 20:
            loss = loss * float("nan")
        return loss, metrics, features

    monkeypatch.setattr(RSSMWorldModel, "loss", poisoned)
    config = DreamerConfig(**{**TINY_RUN, "total_steps": 120, "checkpoint_every": 50})
    # updates follow real steps 50, 51, ...: the 20th comes after real step 69
    with pytest.raises(NonFiniteError, match=r"world model's loss is nan.* at real step 69 \(seed 0\)"):
        train(config, seed=0, out_dir=tmp_path, progress=False)
    saved = Checkpoint(tmp_path / "checkpoint.pt").load()
    assert saved["learner"]["real_steps"] == 50
    for value in saved["model"]["world_model"].values():
        assert torch.isfinite(value).all()


def test_non_finite_targets_raise_non_finite_error(tmp_path, monkeypatch):
    """A NaN world reward, or NaN imagined rewards, raise NonFiniteError (not an index error)."""
    original = RobotWorld.step
    count = {"n": 0}

    def corrupted(self, lanes, x, a, rng):
        x_next, r, terminated = original(self, lanes, x, a, rng)
        count["n"] += 1
        return x_next, (np.array([np.nan]) if count["n"] >= 60 else r), terminated

    monkeypatch.setattr(RobotWorld, "step", corrupted)
    config = DreamerConfig(**{**TINY_RUN, "total_steps": 120, "checkpoint_every": 50})
    with pytest.raises(NonFiniteError, match=r"at real step \d+ \(seed 0\)"):
        train(config, seed=0, out_dir=tmp_path, progress=False)
    agent = ActorCritic(3, 1, config, torch.Generator().manual_seed(0))
    rewards = torch.zeros(5, 4)
    rewards[2, 1] = float("nan")
    with pytest.raises(NonFiniteError):
        agent.update(torch.zeros(6, 4, 3), torch.zeros(5, 4), rewards, torch.ones(5, 4))


# -- 10. configuration --------------------------------------------------------------------------

def test_config_checks_names_sizes_and_round_trips():
    """Bad names and image sizes raise ValueError; to_dict/from_dict round-trips; unknown keys refused."""
    for bad in (dict(observation="rgb"), dict(latent="discrete"), dict(actor_gradient="sac"),
                dict(observation="pixels", image_size=24), dict(observation="pixels", image_size=8),
                dict(observation="pixels", image_size=0), dict(seq_len=1), dict(gamma=1.5),
                dict(min_std=0.5, max_std=0.2), dict(horizon=0), dict(init_steps=-1)):
        with pytest.raises(ValueError):
            DreamerConfig(**bad)
    for size in (16, 32, 64):
        assert DreamerConfig(observation="pixels", image_size=size).obs_shape == (size, size, 3)
    assert DreamerConfig().obs_shape == (4,)
    config = DreamerConfig(observation="pixels", latent="gaussian", actor_gradient="reinforce",
                           image_size=16, deter=48, maze_map="S.G\n", shaping=False, gamma=0.9)
    again = DreamerConfig.from_dict(config.to_dict())
    assert again == config and again.to_dict() == config.to_dict()
    assert DreamerConfig.paper_like().image_size == 64
    with pytest.raises(ValueError, match="unknown"):
        DreamerConfig.from_dict({**config.to_dict(), "no_such_setting": 1})


def test_a_frame_of_the_mazes_aspect_is_read_by_a_cnn_of_its_shape():
    """frame="fit": 32 x 48 for the 6 x 9 maze (16 x 24 at image_size 16); the encoder halves
    both sides three times (to 4 x 6: 16 channels x 24 cells), reads the right-most column,
    and the decoder draws the whole 32 x 48 frame; widths that do not halve refuse."""
    from dyna_robot.dreamer.networks import ConvDecoder, ConvEncoder
    config = DreamerConfig(observation="pixels", frame="fit", robot_colour="red", robot_min_pixels=6.0)
    assert config.obs_shape == (32, 48, 3) == config.make_env().observation_space.shape
    assert DreamerConfig(observation="pixels", frame="fit", image_size=16).obs_shape == (16, 24, 3)
    assert DreamerConfig(observation="pixels", frame="fit", maze_map="S.G\n").obs_shape == (32, 96, 3)
    torch.manual_seed(0)
    encoder, decoder = ConvEncoder((32, 48), 4), ConvDecoder(10, (32, 48), 4)
    assert encoder.embed_dim == 16 * 4 * 6
    image = torch.randint(0, 256, (2, 3, 32, 48, 3), dtype=torch.uint8)
    assert encoder(image).shape == (2, 3, 16 * 4 * 6)
    edited = image.clone()
    edited[..., :, 47, :] = 255 - edited[..., :, 47, :]
    assert not torch.allclose(encoder(image), encoder(edited))  # the last column is read
    out = decoder(torch.randn(2, 3, 10))
    assert out.shape == (2, 3, 32, 48, 3)
    out.pow(2).mean((0, 1, 2, 4))[-1].backward()  # the last column comes from the projection
    assert decoder.project.weight.grad.abs().sum() > 0
    assert ConvEncoder(32, 4).embed_dim == 16 * 4 * 4  # the square frame as before
    for bad in ((32, 44), (24, 24), (32, 4)):
        with pytest.raises(ValueError):
            ConvEncoder(bad, 4)
    model = RSSMWorldModel(DreamerConfig(**TINY, observation="pixels", frame="fit"), ACT_DIM,
                       torch.Generator().manual_seed(0))
    batch = {"obs": torch.randint(0, 256, (2, 4, 16, 24, 3), dtype=torch.uint8),
             "action": torch.zeros(2, 4, ACT_DIM), "reward": torch.zeros(2, 4),
             "is_first": torch.zeros(2, 4), "is_terminal": torch.zeros(2, 4)}
    loss, _, features = model.loss(batch, torch.Generator().manual_seed(0))
    assert torch.isfinite(loss) and model.decode(features).shape == (2, 4, 16, 24, 3)
    for bad in (dict(frame="round"), dict(robot_colour="green"),
                dict(frame="fit", maze_map="S......\n.......\n.......\n.......\n.......\n......G\n")):
        with pytest.raises(ValueError):
            DreamerConfig(observation="pixels", **bad)


# -- 11. the sequence replay --------------------------------------------------------------------

def test_replay_chunks_are_consecutive_and_never_cross_the_write_point():
    """Replay chunks are consecutive, never cross the ring's write point, and state_dict round-trips."""
    replay = SequenceReplay(10, (1,), np.float32, ACT_DIM)
    for i in range(6):  # not yet full
        replay.add([i], [i, -i], float(i), i == 0, False)
    rng = np.random.default_rng(0)
    chunk = replay.sample(200, 4, rng)
    assert chunk["obs"].shape == (200, 4, 1) and chunk["action"].shape == (200, 4, 2)
    assert (np.diff(chunk["obs"][..., 0], axis=1) == 1).all()
    assert set(chunk["obs"][:, 0, 0].tolist()) == {0, 1, 2}
    np.testing.assert_array_equal(chunk["reward"], chunk["obs"][..., 0])
    np.testing.assert_array_equal(chunk["is_first"], chunk["obs"][..., 0] == 0)
    for i in range(6, 13):  # 13 steps in 10 places: steps 3 .. 12 remain, next write at 3
        replay.add([i], [i, -i], float(i), False, i == 12)
    assert len(replay) == 10 and replay.next == 3
    chunk = replay.sample(500, 4, rng)
    obs = chunk["obs"][..., 0]
    assert (np.diff(obs, axis=1) == 1).all()  # consecutive: never from step 12 back to 3
    assert set(obs[:, 0].tolist()) == set(range(3, 10))  # every start from the oldest on
    np.testing.assert_array_equal(chunk["action"][..., 0], obs)
    np.testing.assert_array_equal(chunk["is_terminal"], obs == 12)
    with pytest.raises(ValueError):
        replay.sample(1, 11, rng)
    copy = SequenceReplay(10, (1,), np.float32, ACT_DIM)
    copy.load_state_dict(replay.state_dict())
    assert len(copy) == 10 and copy.next == 3
    for r in (replay, copy):
        r.add([13], [13, -13], 13.0, True, False)
    a = replay.sample(50, 5, np.random.default_rng(1))
    b = copy.sample(50, 5, np.random.default_rng(1))
    for name in a:
        np.testing.assert_array_equal(a[name], b[name])
    assert set(a["obs"][:, 0, 0].tolist()) == set(range(4, 10))


@pytest.mark.slow
def test_a_quick_dreamer_run_learns_the_corridor(tmp_path):
    """The whole loop from state learns a 4-cell corridor: the untrained policy fails, the learned one gets to G fast."""
    config = DreamerConfig(deter=32, stoch=4, classes=4, hidden=32, layers=1, batch_size=8,
                           seq_len=16, horizon=10, imagine_starts=64, reward_bins=41,
                           total_steps=400, init_steps=100, max_episode_steps=40,
                           maze_map="S...G\n", eval_every=100, eval_episodes=2, checkpoint_every=0)
    # seed 3: a seed whose untrained policy fails, so that success must be learned (the
    # untrained mean action is one fixed direction, which reaches G at some seeds: at 0 of
    # the seed streams since the SeedSequence fix). Seeds 1-3 all reach 1.0 in about 8
    # steps at some evaluation; seed 1 falls back to 0 by the last (the collapse after
    # success of the Dreamer issue), so this test checks learning, not keeping
    rows = train(config, seed=3, out_dir=tmp_path, progress=False)["rows"]
    assert rows[0]["eval_success"] == 0.0 and rows[0]["eval_steps"] == 40
    assert rows[-1]["eval_success"] == 1.0
    assert rows[-1]["eval_steps"] <= 12  # about 8 steps: straight to G, not a lucky wander
    # one update after every real step from the 100th (the random start's last) to the 400th
    assert rows[-1]["updates"] == 301

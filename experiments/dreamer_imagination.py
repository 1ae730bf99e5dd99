"""Does Dreamer's world model learn the robot's latent dynamics? Open-loop imagination of
15 future frames against copying the last frame.

Data: pixel observations of the robot maze, 32 high and 48 wide (the maze-aspect frame:
the 6 x 9 maze's aspect, no border bands) with the robot drawn 6 px across in red
(``--frame square --robot-colour blue --robot-pixels 3`` gives the first Dreamer settings'
32 x 32 frames), under a random policy that holds each random action for 8 steps
(training: 6000 steps; held out: 1500 steps; each replay from a stream of its own of the
run's seed). The world model of ``dreamer_robot`` (CPU configuration) is trained alone on
the training replay, 16 sequences of 32 steps per update, 4500 updates. Then, on held-out sequences that
stay inside one episode: the model filters 5 real context frames, and imagines the next
15 from their actions alone, never seeing those frames.

Claims tested (the targets):
1. the open-loop prediction beats the trivial predictor that copies the last context
   frame, at k = 5 and k = 15 (mean squared pixel error on held-out data): otherwise the
   latent dynamics are not learned;
2. (ours) on the pixels where the robot is (where the real frame
   differs from the empty maze) it beats both copying the last frame and the training
   data's mean frame, and over the whole frame it beats the mean frame: a model that
   draws the empty maze beats copying the last frame -- which shows the robot in the
   wrong place -- without having learned any dynamics; only this test tells the two
   apart;
3. the reward head's prediction on held-out real sequences beats predicting the
   training data's mean reward.
Also drawn: the open loop of the held-out window in which the real robot moves farthest
(``dreamer_imagination_frames.png``; chosen on the real frames, not the model's), and
reconstructions of held-out frames as training goes on
(``dreamer_imagination_reconstructions.png``).
"""

from __future__ import annotations

import time

import numpy as np
import torch

from dyna_robot.dreamer import DreamerConfig
from dyna_robot.dreamer.networks import image_target
from dyna_robot.dreamer.frames import decode_frames, encode_frames
from dyna_robot.dreamer.replay import FIELDS, as_tensors, random_replay
from dyna_robot.dreamer.run import QUICK
from dyna_robot.dreamer.world_model import RSSMWorldModel as WorldModel  # the RSSM world model
from dyna_robot.infra.experiment import Experiment, Progress, main
from dyna_robot.infra.rules import Rule, Test, claim_by_rule, sized, sized_arg
from dyna_robot.infra.plotting import PALETTE, save, subplots
from dyna_robot.seeding import numpy_generator, spawn_streams, torch_generator

CONTEXT, FUTURE = 5, 15
CHECK_K = (5, 15)
# DEVIATION: dreamer_robot's config draws 32 x 32 frames, a third of them border
# bands, with a 3 px blue robot, under 1 % of the squared error, which the decoder left out
# (the first Dreamer settings' run). Here the frame has the maze's aspect (48 x 32, V3's
# are square) and the robot is drawn 6 px across (twice its true size) in red.
FRAME = dict(frame="fit", robot_colour="red", robot_min_pixels=6.0)


def add_arguments(parser):
    parser.add_argument("--updates", type=int, default=None, help="world-model updates (default 4500)")
    parser.add_argument("--device", default="cpu", help="torch device: cpu or cuda")
    parser.add_argument("--frame", default=FRAME["frame"], choices=("square", "fit"),
                        help="the pixel frame (DreamerConfig.frame; default fit)")
    parser.add_argument("--robot-colour", default=FRAME["robot_colour"], choices=("blue", "red"),
                        help="the robot's colour (default red)")
    parser.add_argument("--robot-pixels", type=float, default=FRAME["robot_min_pixels"],
                        help="the robot is drawn at least this many pixels across (default 6)")


def held_out_sequences(replay, length: int, limit: int):
    """Every window of ``length`` steps that begins an episode's step and crosses no episode
    start after its first step, taken ``length`` apart: dict of (n, length, ...) arrays."""
    firsts = replay.is_first[:len(replay)]
    starts = []
    i = 0
    while i + length <= len(replay) and len(starts) < limit:
        if not firsts[i + 1:i + length].any():
            starts.append(i)
            i += length
        else:
            i += 1
    index = np.array(starts)[:, None] + np.arange(length)[None, :]
    return {name: getattr(replay, name)[index] for name in FIELDS}


def held_out_batch(arrays: dict, device) -> dict:
    """Held-out windows as tensors; each starts the filter afresh at its first step."""
    out = as_tensors(arrays, device)
    out["is_first"][:, 0] = 1.0
    return out


def to_image(prediction: torch.Tensor) -> np.ndarray:
    """Decoder units [-0.5, 0.5] -> uint8."""
    return np.clip(np.rint((prediction.cpu().numpy() + 0.5) * 255), 0, 255).astype(np.uint8)


def train_world_model(config, train, held, updates: int, streams, device, example: int = 0):
    """The world model trained alone on the training replay; reconstructions of the first 8
    frames of held-out window ``example`` at 5 points of training, the open loop's errors
    at k = 5 and 15 at 11 points, the losses per update and the CPU seconds per update (the
    evaluations' included)."""
    model = WorldModel(config, 2, torch_generator(streams["model_init"])).to(device)
    generator = torch_generator(streams["model_sample"], device)
    rng = numpy_generator(streams["batches"])
    snapshot_at = sorted({int(u) for u in np.linspace(0, updates, 5)})
    evaluate_at = sorted({int(u) for u in np.linspace(0, updates, 11)})
    recon_frames, losses, started = [], [], time.process_time()
    during = {"updates": [], "whole": {k: [] for k in CHECK_K}, "robot": {k: [] for k in CHECK_K}}
    progress = Progress("dreamer_imagination: world-model updates")
    for u in range(updates + 1):
        if u in snapshot_at:  # reconstructions of held-out frames as training goes on
            with torch.no_grad():
                features, _, _ = model.observe({k: v[example:example + 1, :8] for k, v in held.items()},
                                               generator)
                recon_frames.append(to_image(model.decode(features)[0]))
        if u in evaluate_at:  # the open loop's errors as training goes on: would more updates
            # help? (a generator of their own, so that they change no draw of the training)
            o = open_loop_errors(model, torch_generator(streams["during_training"], device),
                                 config, held, device)
            during["updates"].append(u)
            for k in CHECK_K:
                during["whole"][k].append(float(o["whole"][k - 1]))
                during["robot"][k].append(float(o["robot"][k - 1]))
        if u == updates:
            break
        raw = train.sample(config.batch_size, config.seq_len, rng)
        batch = as_tensors(raw, device)
        metrics, _ = model.train_step(batch, generator)
        losses.append([metrics["recon_loss"], metrics["reward_loss"], metrics["kl"]])
        progress(u + 1, updates)
    seconds_per_update = (time.process_time() - started) / max(updates, 1)
    return model, generator, {"recon_frames": recon_frames, "losses": losses, "during": during,
                              "snapshot_at": snapshot_at, "seconds_per_update": seconds_per_update}


def robot_pixels(frames: torch.Tensor, empty: torch.Tensor) -> torch.Tensor:
    """1 where a frame (decoder units) is not the empty maze: the robot's pixels (..., H, W)."""
    return ((frames - empty).abs().amax(-1) > 0.04).float()


def on_robot(prediction, future, robot) -> np.ndarray:
    """Mean squared error per k over the robot's pixels (and channels) of every window."""
    squared = ((prediction - future) ** 2).mean(-1)
    return ((squared * robot).sum((0, 2, 3)) / robot.sum((0, 2, 3)).clamp(min=1)).cpu().numpy()


def open_loop_errors(model, generator, config, held, device) -> dict:
    """The open-loop prediction of the held-out windows and its squared pixel error per k,
    over the whole frame and on the robot's pixels (unweighted)."""
    was_training = model.training
    model.eval()
    with torch.no_grad():
        predicted, predicted_reward = model.open_loop(held, CONTEXT, generator)
        future = image_target(held["obs"][:, CONTEXT:])
        empty = image_target(torch.as_tensor(config.make_env().background_image(), device=device))
        robot = robot_pixels(future, empty)  # (windows, k, H, W)
        whole = ((predicted - future) ** 2).mean((0, 2, 3, 4)).cpu().numpy()
    model.train(was_training)
    return {"predicted": predicted, "predicted_reward": predicted_reward, "whole": whole,
            "robot": on_robot(predicted, future, robot), "future": future, "empty": empty,
            "robot_mask": robot}


def example_window(held, config, device) -> tuple[int, float]:
    """The window drawn in the figures (frames and reconstructions): the held-out window
    whose real robot travels farthest (the centroid of its pixels, summed over the steps
    from the last context frame on), chosen on the real frames before training. Returns
    (its index, pixels travelled)."""
    empty = image_target(torch.as_tensor(config.make_env().background_image(), device=device))
    mask = robot_pixels(image_target(held["obs"][:, CONTEXT - 1:]), empty)  # (windows, 1 + k, H, W)
    rows = torch.arange(mask.shape[-2], device=device, dtype=torch.float32)[:, None]
    cols = torch.arange(mask.shape[-1], device=device, dtype=torch.float32)[None, :]
    area = mask.sum((-2, -1)).clamp(min=1)
    centre = torch.stack([(mask * rows).sum((-2, -1)) / area, (mask * cols).sum((-2, -1)) / area], -1)
    travel = (centre[:, 1:] - centre[:, :-1]).norm(dim=-1).sum(1)
    example = int(travel.argmax())
    return example, float(travel[example])


def imagination_errors(model, generator, config, train, held, device) -> dict:
    """On the held-out windows: the open-loop prediction's squared pixel error per k, the
    copy-last-frame and mean-frame predictors', the same on the robot's pixels only, and the
    reward head's errors."""
    o = open_loop_errors(model, generator, config, held, device)
    model.eval()
    with torch.no_grad():
        predicted, predicted_reward, future, empty, robot = (
            o["predicted"], o["predicted_reward"], o["future"], o["empty"], o["robot_mask"])
        last = image_target(held["obs"][:, CONTEXT - 1:CONTEXT])
        copy_error = ((last - future) ** 2).mean((0, 2, 3, 4)).cpu().numpy()
        mean_frame = image_target(torch.as_tensor(train.obs[:len(train)], device=device)).mean(0)
        mean_error = ((mean_frame - future) ** 2).mean((0, 2, 3, 4)).cpu().numpy()
        robot_error = {"model": o["robot"], "copy": on_robot(last.expand_as(future), future, robot),
                       "mean frame": on_robot(mean_frame.expand_as(future), future, robot)}
        features, _, _ = model.observe(held, generator)
        filtered_reward = model.reward(features)[:, 1:]  # index 0 starts the filter: no reward
    true_reward = held["reward"][:, 1:]
    mean_reward = float(train.reward[:len(train)][~train.is_first[:len(train)]].mean())
    return {"predicted": predicted, "model_error": o["whole"], "copy_error": copy_error,
            "mean_error": mean_error, "robot_error": robot_error,
            "reward_mse": float(((filtered_reward - true_reward) ** 2).mean()),
            "mean_reward": mean_reward,
            "mean_reward_mse": float(((true_reward - mean_reward) ** 2).mean()),
            "open_loop_reward_mse": float(((predicted_reward - held["reward"][:, CONTEXT:]) ** 2).mean())}


def run(args) -> dict:
    base = {**sized(args, quick=dict(QUICK), full={}), "device": args.device}
    config = DreamerConfig(**{**base, "observation": "pixels", "frame": args.frame,
                              "robot_colour": args.robot_colour,
                              "robot_min_pixels": args.robot_pixels})
    train_steps, test_steps = sized(args, quick=(400, 200), full=(6000, 1500))
    # 4500 updates (the first Dreamer settings' run: 3000), about 26 CPU-minutes; at 600 the decoder
    # drew no robot yet, at 1500 a blurred one that lagged the real robot
    updates = sized_arg(args, "updates", quick=20, full=4500)
    torch.set_num_threads(1)
    # (a stream added at the end leaves the others' draws as they were)
    streams = spawn_streams(args.seed, ("train_replay", "test_replay", "model_init", "model_sample",
                                        "batches", "during_training"))
    train = random_replay(config, train_steps, streams["train_replay"])
    test = random_replay(config, test_steps, streams["test_replay"])
    device = torch.device(config.device)
    held = held_out_batch(held_out_sequences(test, CONTEXT + FUTURE, 64), device)
    example, travel = example_window(held, config, device)
    model, generator, training = train_world_model(config, train, held, updates, streams, device,
                                                   example)
    e = imagination_errors(model, generator, config, train, held, device)
    claims = [imagination_beats_copying(e, len(held["obs"]), updates),
              imagination_moves_the_robot(e),
              the_reward_head_beats_the_mean(e)]
    return {
        "series": {"k": list(range(1, FUTURE + 1)), "model_error": e["model_error"],
                   "copy_error": e["copy_error"], "mean_error": e["mean_error"],
                   "robot_error": e["robot_error"],
                   "losses": np.array(training["losses"]), "snapshot_updates": training["snapshot_at"],
                   "during_training": training["during"],
                   "example_window": example, "example_travel_pixels": travel,
                   "real_frames": encode_frames(held["obs"][example].cpu().numpy()),
                   "predicted_frames": encode_frames(to_image(e["predicted"][example])),
                   "reconstructions": encode_frames(np.stack(training["recon_frames"])),
                   "reward_mse": e["reward_mse"], "mean_reward_mse": e["mean_reward_mse"],
                   "open_loop_reward_mse": e["open_loop_reward_mse"]},
        "claims": claims,
        "config": {"world_model": config.to_dict(), "updates": updates, "train_steps": train_steps,
                   "test_steps": test_steps, "context": CONTEXT, "future": FUTURE,
                   "hold": 8},
        "timing": {"cpu_s_per_update": training["seconds_per_update"]},  # machine-dependent
    }


def plot(record, path):
    s = record["series"]
    real = decode_frames(s["real_frames"])
    predicted = decode_frames(s["predicted_frames"])
    context = record["config"]["context"]
    shown = [1, 2, 3, 5, 8, 10, 12, 15]
    fig, axes = subplots(3, len(shown), width=11.0, height=4.6)
    for j, k in enumerate(shown):
        axes[0, j].imshow(real[context + k - 1])
        axes[0, j].set_title(f"k = {k}", fontsize=8)
        axes[1, j].imshow(predicted[k - 1])
        axes[2, j].imshow(real[context - 1])
        for i in range(3):
            axes[i, j].set_xticks([])
            axes[i, j].set_yticks([])
    axes[0, 0].set_ylabel("real", fontsize=8)
    axes[1, 0].set_ylabel("imagined", fontsize=8)
    axes[2, 0].set_ylabel("copy last", fontsize=8)
    fig.suptitle(f"Open loop after {context} real frames (the held-out window whose robot "
                 f"travels farthest, {s.get('example_travel_pixels', float('nan')):.0f} px)",
                 fontsize=9)
    save(fig, path.with_name(path.stem + "_frames.png"))

    fig, axes = subplots(1, 4, width=20.0, height=4.0)
    for ax, errors, title in ((axes[0, 0], {"model": s["model_error"], "copy": s["copy_error"],
                                             "mean frame": s["mean_error"]}, "the whole frame"),
                              (axes[0, 1], s["robot_error"], "the robot's pixels only")):
        ax.plot(s["k"], errors["model"], "o-", color=PALETTE[0], label="world model, open loop")
        ax.plot(s["k"], errors["copy"], "s--", color=PALETTE[1], label="copy the last context frame")
        ax.plot(s["k"], errors["mean frame"], "^:", color=PALETTE[2], label="the training data's mean frame")
        ax.set_xlabel("steps beyond the context, k")
        ax.set_ylabel("mean squared pixel error (held out)")
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=8)
    ax = axes[0, 2]
    losses = np.asarray(s["losses"], dtype=float)
    for i, (name, color) in enumerate(zip(("reconstruction", "reward", "KL"), PALETTE)):
        ax.plot(np.arange(1, len(losses) + 1), losses[:, i], color=color, lw=0.8, label=name)
    ax.set_yscale("log")
    ax.set_xlabel("world-model update")
    ax.set_ylabel("training loss")
    ax.legend(fontsize=8)
    ax.set_title(f"held-out reward MSE {s['reward_mse']:.4f} (mean predictor "
                 f"{s['mean_reward_mse']:.4f})", fontsize=9)
    ax = axes[0, 3]
    during = s.get("during_training")
    if during:
        for measure, errors, baseline, colour, marker in (
                ("robot's pixels", during["robot"], s["robot_error"]["mean frame"], PALETTE[0], "o"),
                ("whole frame", during["whole"], s["mean_error"], PALETTE[3], "s")):
            for k, style in zip(CHECK_K, ("-", "--")):
                values = np.asarray(errors[str(k)] if str(k) in errors else errors[k], dtype=float)
                ax.plot(during["updates"], values, style, marker=marker, color=colour, ms=3,
                        label=f"{measure}, k = {k}")
                ax.axhline(float(baseline[k - 1]), color=colour, ls=style, lw=0.7, alpha=0.6)
        ax.set_yscale("log")
        ax.set_xlabel("world-model update")
        ax.set_ylabel("open-loop error (held out)")
        ax.set_title("as training goes on (thin lines: the mean frame)", fontsize=9)
        ax.legend(fontsize=7)
    save(fig, path)

    recon = decode_frames(s["reconstructions"])
    real_first = real[:recon.shape[1]]
    fig, axes = subplots(len(recon) + 1, recon.shape[1], width=8.0, height=1.1 * (len(recon) + 1))
    for j in range(recon.shape[1]):
        axes[0, j].imshow(real_first[j])
        for i in range(len(recon)):
            axes[i + 1, j].imshow(recon[i, j])
    for ax in axes.flat:
        ax.set_xticks([])
        ax.set_yticks([])
    axes[0, 0].set_ylabel("real", fontsize=7)
    for i, u in enumerate(s["snapshot_updates"]):
        axes[i + 1, 0].set_ylabel(f"{u} upd.", fontsize=7)
    fig.suptitle("Reconstructions (filtered, held out) during training", fontsize=9)
    save(fig, path.with_name(path.stem + "_reconstructions.png"))


# -- the claims, each with its rule ---------------------------------------------------------

BEATS_COPY = Rule(
    reproduced=Test("the model is below the copy at both",
                    lambda m: all(m["model"][k] < m["copy"][k] for k in m["model"])),
    partly=Test("at one", lambda m: any(m["model"][k] < m["copy"][k] for k in m["model"])))


def imagination_beats_copying(e, n_windows, updates) -> dict:
    """1. The open-loop prediction beats copying the last frame."""
    model_error, copy_error = e["model_error"], e["copy_error"]
    return claim_by_rule(
        "The world model's open-loop prediction beats copying the last context frame at "
        "k = 5 and k = 15 on held-out data.", BEATS_COPY,
        {"model": {k: model_error[k - 1] for k in CHECK_K}, "copy": {k: copy_error[k - 1] for k in CHECK_K}},
        "mean squared pixel error (0-1 units) at k = 5: model "
        f"{model_error[4]:.5f}, copy {copy_error[4]:.5f}; at k = 15: model "
        f"{model_error[14]:.5f}, copy {copy_error[14]:.5f}; {n_windows} held-out "
        f"windows, {CONTEXT} context frames, {updates} updates")


def _moves_the_robot(m, k) -> bool:
    """At k, the model is below copy-last and the mean frame on the robot's pixels, and
    below the mean frame over the whole frame."""
    return bool(m["model, robot"][k] < m["copy, robot"][k]
                and m["model, robot"][k] < m["mean frame, robot"][k]
                and m["model"][k] < m["mean frame"][k])


MOVES_THE_ROBOT = Rule(
    reproduced=Test("at both k, on the robot's pixels the model is below the copy and the "
                    "mean frame, and over the whole frame below the mean frame",
                    lambda m: all(_moves_the_robot(m, k) for k in m["model"])),
    partly=Test("all three at one k", lambda m: any(_moves_the_robot(m, k) for k in m["model"])))


def imagination_moves_the_robot(e) -> dict:
    """2. (ours) On the robot's pixels the open loop beats copying and the mean
    frame; over the whole frame it beats the mean frame."""
    model_error, mean_error, robot_error = e["model_error"], e["mean_error"], e["robot_error"]
    return claim_by_rule(
        "(ours) On the robot's pixels the open-loop prediction beats both copying the last "
        "context frame and the training data's mean frame at k = 5 and k = 15, and over the "
        "whole frame it beats the mean frame: the latent dynamics move the robot.",
        MOVES_THE_ROBOT,
        {name: {k: values[k - 1] for k in CHECK_K}
         for name, values in (("model, robot", robot_error["model"]),
                              ("copy, robot", robot_error["copy"]),
                              ("mean frame, robot", robot_error["mean frame"]),
                              ("model", model_error), ("mean frame", mean_error))},
        "mean squared error on the pixels where the robot is (0-1 units), k = 5: model "
        f"{robot_error['model'][4]:.4f}, copy {robot_error['copy'][4]:.4f}, mean frame "
        f"{robot_error['mean frame'][4]:.4f}; k = 15: model {robot_error['model'][14]:.4f}, copy "
        f"{robot_error['copy'][14]:.4f}, mean frame {robot_error['mean frame'][14]:.4f}; over the "
        f"whole frame the model's error is {model_error[4]:.5f} (k = 5) and "
        f"{model_error[14]:.5f} (k = 15), the mean frame's {mean_error[4]:.5f} and "
        f"{mean_error[14]:.5f}")


REWARD_HEAD = Rule(Test("below the mean's", lambda m: m["model"] < m["mean"]))


def the_reward_head_beats_the_mean(e) -> dict:
    """3. The reward head beats the training mean reward."""
    return claim_by_rule(
        "The reward head predicts held-out rewards better than the training mean reward.",
        REWARD_HEAD, {"model": e["reward_mse"], "mean": e["mean_reward_mse"]},
        f"reward MSE on filtered held-out states {e['reward_mse']:.4f} against "
        f"{e['mean_reward_mse']:.4f} for the mean ({e['mean_reward']:.3f}); open loop (imagined "
        f"from the context) {e['open_loop_reward_mse']:.4f}")


EXPERIMENT = Experiment(
    name="dreamer_imagination", report_figure="— (Dreamer)", group="robot",
    title="Dreamer's world model: 15 imagined frames against copying the last one",
    run=run, plot=plot, add_arguments=add_arguments, minutes=30, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))

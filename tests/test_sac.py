"""SAC: the losses against worked examples, the fast update against the CleanRL-style reference,
the schedules, parameter sharing in the replay buffer, the predictor inside collection,
bit-for-bit resume, the CLI, and the errors."""

from __future__ import annotations

import copy
import csv
import dataclasses
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from policies.actors import GaussianActor, UncertaintyAwareActor
from policies.critics import TwinQCritic
from trainers.sac.config import PRESETS, TrainConfig, resolve_config
from trainers.sac.learner import (
    SoftActorCritic,
    actor_loss,
    critic_loss,
    critic_target,
    entropy_log_prob,
    temperature_loss,
)
from trainers.sac.reference import ReferenceSAC
from trainers.sac.schedules import LearningRateSchedule, TemperatureSchedule

N_BEAMS = 24


# ---------------------------------------------------------------------------- worked examples
@pytest.mark.parametrize("alpha, y0", [
    (0.1, 1.0 + 0.99 * (4.0 - 0.1 * -1.5)),      # = 5.1085: the entropy bonus raises the target
    (-0.01, 1.0 + 0.99 * (4.0 - 0.01 * 1.5)),    # = 4.94515: negative alpha penalises entropy
])
def test_critic_target_worked_example(alpha, y0):
    reward = torch.tensor([1.0, -20.0, 0.5])
    terminated = torch.tensor([0.0, 1.0, 0.0])     # the third transition is a truncation
    next_q = torch.tensor([[5.0, 3.0, 2.0], [4.0, 10.0, 6.0]])   # min: [4, 3, 2]
    next_log_prob = torch.tensor([-1.5, 0.7, 0.2])
    y = critic_target(reward, terminated, next_q, next_log_prob, alpha, 0.99)
    y2 = 0.5 + 0.99 * (2.0 - alpha * 0.2)
    torch.testing.assert_close(y, torch.tensor([y0, -20.0, y2]))
    assert y[0].item() == pytest.approx(5.1085 if alpha > 0 else 4.94515, abs=1e-5)


def test_critic_loss_worked_example():
    q = torch.tensor([[1.0, 2.0], [3.0, 0.0]])
    # q1: ((1-2)^2 + (2-1)^2) / 2 = 1;  q2: ((3-2)^2 + (0-1)^2) / 2 = 1
    assert critic_loss(q, torch.tensor([2.0, 1.0])).item() == pytest.approx(2.0)


@pytest.mark.parametrize("alpha, expected", [
    (0.1, ((0.1 * -1.0 - 2.0) + (0.1 * 0.5 + 4.0)) / 2),      # = 0.975
    (-0.01, ((0.01 - 2.0) + (-0.005 + 4.0)) / 2),             # = 1.0025
])
def test_actor_loss_worked_example(alpha, expected):
    q_pi = torch.tensor([[2.0, -1.0], [3.0, -4.0]])              # min: [2, -4]
    log_prob = torch.tensor([-1.0, 0.5], requires_grad=True)
    loss = actor_loss(q_pi, log_prob, alpha)
    assert loss.item() == pytest.approx(expected)
    assert expected == pytest.approx(0.975 if alpha > 0 else 1.0025)
    loss.backward()
    # d loss / d log_prob = alpha / B: with alpha < 0 the actor is pushed to raise log pi,
    # i.e. to lower its entropy
    torch.testing.assert_close(log_prob.grad, torch.full((2,), alpha / 2))


def test_temperature_loss_worked_example():
    log_alpha = torch.tensor(math.log(0.2), requires_grad=True)
    log_prob = torch.tensor([-1.0, -3.0])
    loss = temperature_loss(log_alpha, log_prob, target_entropy=-2.0)
    # -0.2 * ((-1 - 2) + (-3 - 2)) / 2 = 0.8; d/d log_alpha = the same (d e^x / dx = e^x)
    assert loss.item() == pytest.approx(0.8)
    loss.backward()
    assert log_alpha.grad.item() == pytest.approx(0.8)


def test_entropy_log_prob_worked_example():
    log_prob, log_det = torch.tensor([-1.0, 0.5]), torch.tensor([-0.5, -2.0])
    for alpha in (0.1, 0.0):
        assert torch.equal(entropy_log_prob(log_prob, log_det, alpha, "gaussian"), log_prob)
    assert torch.equal(entropy_log_prob(log_prob, log_det, -0.01, "action"), log_prob)
    # alpha < 0: log N(u) = log_prob + log_det = [-1.5, -1.5]; alpha log N(u) - |alpha| log_det
    # = -0.01 * ([-1.5, -1.5] + [-0.5, -2.0]) = -0.01 * [-2, -3.5]
    torch.testing.assert_close(entropy_log_prob(log_prob, log_det, -0.01, "gaussian"),
                               torch.tensor([-2.0, -3.5]))


@pytest.mark.parametrize("negative_alpha", ["action", "gaussian"])
def test_negative_alpha_on_the_squashed_action_rewards_saturation(negative_alpha):
    """Why a negative alpha acts on the Gaussian before the squashing: on the squashed action's
    log-density the actor loss is unbounded below as the mean saturates."""
    from policies import squashed_gaussian as sg

    low, high = torch.tensor(sg.ACTION_LOW), torch.tensor(sg.ACTION_HIGH)
    log_std, noise = torch.full((1, 2), -1.0), torch.tensor([[0.3, -0.2]])
    losses = []
    for scale in (1.0, 10.0, 100.0):
        mean = (scale * torch.tensor([[0.5, -0.5]])).requires_grad_()
        _, lp, det = sg.sample(mean, log_std, low, high, noise)
        loss = actor_loss(torch.zeros(2, 1), entropy_log_prob(lp, det, -0.01, negative_alpha),
                          alpha=-0.01)                       # Q = 0: the entropy term alone
        (grad,) = torch.autograd.grad(loss, mean)
        losses.append(loss.item())
        outward = -grad * mean.sign()                         # descent direction along |mean|
        assert (outward > 0).all() if negative_alpha == "action" else (outward < 0).all()
    if negative_alpha == "action":
        assert losses[0] > losses[1] > losses[2] + 1.0        # unbounded below
    else:
        assert losses[0] < losses[1] < losses[2]              # saturation costs


def test_a_run_is_built_only_from_a_resolved_configuration(tmp_path):
    """Trainer (and assemble_run) take a resolved configuration and name what is unset;
    train() resolves a configuration that is not yet, and saves the resolved one."""
    from trainers.sac.trainer import Trainer, train

    raw = TrainConfig(policy="baseline", episodes=1, scenario="random", n_robots=2,
                      max_cycles=5, eval_every=1, eval_episodes=1, learning_starts=1_000,
                      random_transitions=1_000)
    assert "batch_size" in raw.unresolved() and "policy" not in raw.unresolved()
    with pytest.raises(ValueError, match=r"resolved configuration .*unset: \[.*'batch_size'"):
        Trainer(raw, tmp_path / "raw")
    result = train(raw, tmp_path / "run", progress=False)
    saved = TrainConfig.from_json(json.loads((result.run_dir / "config.json").read_text()))
    assert saved.unresolved() == [] and saved.batch_size == raw.resolved().batch_size


def test_every_preset_sets_every_option_and_the_help_shows_the_table(capsys):
    from trainers.cli import main
    from trainers.sac.config import PRESETS

    names = {f.name for f in dataclasses.fields(TrainConfig)}
    for preset, table in PRESETS.items():
        assert set(table) <= names, preset                       # no misspelt option
        cfg = resolve_config(preset, policy="baseline")
        unset = {n for n in names if getattr(cfg, n) is None}
        assert unset <= {"predictor", "n_robots", "max_cycles", "eval_scenario"}, preset
        assert cfg.resolved() == cfg                               # resolving is idempotent
        assert cfg.unresolved() == []
    # --help takes each preset's value from the table (it once said "quick 64" for 128)
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    text = " ".join(re.sub(r"[│╭╮╰╯─]", " ", capsys.readouterr().out).split())
    batch = {p: t.get("batch_size", PRESETS["paper"]["batch_size"]) for p, t in PRESETS.items()}
    assert "Transitions per gradient update. (None: the preset's, " + ", ".join(
        f"{p} {b}" for p, b in batch.items()) + ")" in text


# ---------------------------------------------------------------------------------- schedules
def test_temperature_schedule_reaches_alpha_l_at_the_documented_update_and_stays():
    s = TemperatureSchedule(alpha_h=0.1, alpha_l=-0.01, v_decay=5e-6)
    assert s.floor_update == pytest.approx(22_000)
    assert s(0) == 0.1
    assert s(10_000) == pytest.approx(0.05)
    assert s(21_999) > -0.01
    assert s(22_000) == pytest.approx(-0.01, abs=1e-12)
    for k in (22_001, 30_000, 10**7):
        assert s(k) == -0.01
    with pytest.raises(ValueError, match="alpha_h must be >= alpha_l"):
        TemperatureSchedule(alpha_h=-0.1, alpha_l=0.0)


def test_learning_rate_drops_at_episode_200():
    lr = LearningRateSchedule()
    assert (lr(0), lr(199), lr(200), lr(499)) == (1e-3, 1e-3, 1e-4, 1e-4)


# ------------------------------------------------------------- fast update == reference update
def _small_nets(kind: str, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    if kind == "uncertainty":
        actor = UncertaintyAwareActor(n_beams=N_BEAMS, sigma_lo=0.02, sigma_hi=0.3,
                                      conv_channels=6, fc_sizes=(24, 12), generator=g)
    else:
        actor = GaussianActor(n_beams=N_BEAMS, conv_channels=6, fc_sizes=(24, 12), generator=g)
    return actor, TwinQCritic.for_actor(actor, generator=g)


def _batch(actor, b: int, seed: int) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    n = N_BEAMS
    obs = 4.0 * torch.rand(b, actor.obs_dim, generator=g)
    if isinstance(actor, UncertaintyAwareActor):
        obs[:, 2 * n + 4:] *= 0.1                     # sigma around the calibration
    nxt = (obs + 0.05 * torch.randn(b, actor.obs_dim, generator=g)).clamp(min=0.0)
    return {"obs": obs, "action": torch.rand(b, 2, generator=g) * torch.tensor([1.0, 2.0])
            - torch.tensor([0.0, 1.0]), "reward": torch.randn(b, generator=g),
            "next_obs": nxt, "terminated": (torch.rand(b, generator=g) < 0.2).float()}


@pytest.mark.parametrize("kind, n_updates", [("uncertainty", 3), ("baseline", 1)])
def test_fast_update_computes_the_cleanrl_style_reference_update(kind, n_updates):
    actor, critic = _small_nets(kind)
    # the uncertainty-aware actor's temperature passes through 0: alphas 0.02, 0.005, -0.01
    schedule = TemperatureSchedule(0.02, -0.01, 0.015) if kind == "uncertainty" else None
    ref = ReferenceSAC(copy.deepcopy(actor), critic, alpha=0.1, autotune=schedule is None)
    ours = SoftActorCritic(actor, critic, schedule, alpha_init=0.1)
    g_ours, g_ref = torch.Generator().manual_seed(5), torch.Generator().manual_seed(5)
    for k in range(n_updates):
        batch = _batch(actor, 32, seed=k)
        alpha = ours.alpha
        ours.update(batch, g_ours)
        ref.update(batch, g_ref, alpha=alpha if schedule is not None else None)
    if schedule is not None:
        assert ours.alpha == -0.01                     # decayed per update, down to alpha_l
    tol = {"rtol": 1e-4, "atol": 1e-6}
    for p, q in zip(ours.actor.parameters(), ref.actor.parameters()):
        torch.testing.assert_close(p, q, **tol)
    t = ours.critic.trunk
    for e, (net, target) in enumerate(((ref.qf1, ref.qf1_target), (ref.qf2, ref.qf2_target))):
        torch.testing.assert_close(t.conv1_weight[6 * e:6 * (e + 1)], net.conv1.weight, **tol)
        torch.testing.assert_close(t.fc1_weight[e], net.fc1.weight.T, **tol)
        torch.testing.assert_close(t.out_bias[e, 0], net.out.bias, **tol)
        torch.testing.assert_close(ours.target.trunk.fc2_weight[e], target.fc2.weight.T, **tol)
    # the weights did move
    assert not torch.allclose(ours.critic.trunk.fc1_weight, _small_nets(kind)[1].trunk.fc1_weight)
    if schedule is None:    # the temperature moved the same way (its loss uses other samples)
        assert (ours.log_alpha.item() - math.log(0.1)) * (math.log(ref.alpha) - math.log(0.1)) > 0


# --------------------------------------------------------------------------- runs on the env
@pytest.fixture(scope="module")
def predictor_file(tmp_path_factory) -> Path:
    from policies.predictor import UncertaintyPredictor

    torch.manual_seed(0)  # only to draw this test predictor's weights
    p = UncertaintyPredictor(n_beams=N_BEAMS, hidden_size=8)
    p.set_calibration(0.02, 0.5)
    return p.save(tmp_path_factory.mktemp("pred") / "predictor.pt")


def tiny_config(policy: str, predictor: Path | None = None, **kw) -> TrainConfig:
    options = dict(scenario="circle", n_robots=3, max_cycles=25, episodes=4,
                   env_options={"n_beams": N_BEAMS, "radius": 1.2}, buffer_size=5000,
                   batch_size=16, utd=0.2, learning_starts=30, random_transitions=30,
                   conv_channels=4, fc_sizes=(16, 8), eval_every=2, eval_episodes=1,
                   checkpoint_every=1, lr_drop_episode=2, torch_threads=1, v_decay=1e-3,
                   save_buffer=True)  # the bit-for-bit resumes below need the buffer saved
    options.update(kw)
    return resolve_config("quick", policy=policy,
                          predictor=str(predictor) if predictor else None, **options)


def test_parameter_sharing_one_actor_every_robot_only_real_transitions(tmp_path):
    import uncertain_crowd
    from trainers.sac.trainer import Trainer, episode_seed

    cfg = tiny_config("baseline", episodes=2, random_transitions=0, learning_starts=10**6,
                      max_cycles=12, env_options={"n_beams": N_BEAMS, "radius": 0.5},
                      eval_episodes=0)
    trainer = Trainer(cfg, tmp_path / "run")
    gen_state = trainer.act_gen.get_state()
    for _ in range(2):
        trainer.run_episode()
    buf = trainer.buffer
    n = buf.size
    assert set(buf.robot[:n].tolist()) == {0, 1, 2}      # every robot's transitions, one buffer
    # 1. all robots acted with the one actor: replaying its samples from the same generator state
    #    gives every stored action
    gen = torch.Generator()
    gen.set_state(gen_state)
    # 2. replay the stored actions in a fresh env: one transition per live robot per step, the
    #    reward, termination (arrival / collision only) and next scan of the env
    #    (the quick preset's heading shaping included)
    assert cfg.heading_shaping == 0.5
    env = uncertain_crowd.parallel_env(scenario="circle", n_robots=3, max_cycles=12,
                                       n_beams=N_BEAMS, radius=0.5, heading_shaping=0.5)
    row, seen_terminal, seen_truncation = 0, False, False
    for ep in range(2):
        env.reset(seed=episode_seed(cfg.seed, ep))
        while env.agents:
            live = [int(a.split("_")[1]) for a in env.agents]
            k = len(live)
            rows = slice(row, row + k)
            np.testing.assert_array_equal(buf.robot[rows], live)
            np.testing.assert_array_equal(buf.episode[rows], ep)
            actions = trainer.sac.actor.act(torch.from_numpy(buf.obs[rows]), False, gen).numpy()
            np.testing.assert_array_equal(actions, buf.action[rows])
            obs, rew, term, trunc, _ = env.step(
                {f"robot_{i}": buf.action[row + j] for j, i in enumerate(live)})
            for j, i in enumerate(live):
                a = f"robot_{i}"
                assert buf.reward[row + j] == np.float32(rew[a])
                assert buf.terminated[row + j] == float(term[a])   # truncation stored as 0
                np.testing.assert_array_equal(buf.next_obs[row + j, 2 * N_BEAMS:3 * N_BEAMS],
                                              obs[a][:N_BEAMS])
                seen_terminal |= term[a]
                seen_truncation |= trunc[a]
            row += k
    assert row == n          # nothing else in the buffer: no transition after a robot's last
    assert seen_terminal and seen_truncation   # both kinds of episode end were exercised
    trainer.close()


def test_predictor_inside_collection_gives_the_observation_wrappers_inputs(predictor_file):
    import uncertain_crowd
    from policies.observers import PredictorObserver
    from policies.predictor import UncertaintyPredictor
    from policies.uncertainty_observation import UncertaintyObservation

    pred = UncertaintyPredictor.load(predictor_file)
    kw = dict(scenario="circle", n_robots=3, n_beams=N_BEAMS, radius=0.6, max_cycles=15)
    env = uncertain_crowd.parallel_env(**kw)
    wrapped = UncertaintyObservation(uncertain_crowd.parallel_env(**kw), pred)
    observer = PredictorObserver(pred, 3)
    rng = np.random.default_rng(0)
    for seed in (3, 4):          # two episodes: the hidden state is reset at the episode start
        obs, _ = env.reset(seed=seed)
        wobs, _ = wrapped.reset(seed=seed)
        idx = np.arange(3)
        x = observer.reset(idx, np.stack([obs[f"robot_{i}"] for i in idx]))
        while env.agents:
            for j, i in enumerate(idx):
                np.testing.assert_array_equal(x[j], wobs[f"robot_{i}"])
            live = [int(a.split("_")[1]) for a in env.agents]
            act = {f"robot_{i}": rng.uniform([0, -1], [1, 1]).astype(np.float32) for i in live}
            obs, *_ = env.step(act)
            wobs, *_ = wrapped.step(act)
            idx = np.array(live)
            x = observer.step(idx, np.stack([obs[f"robot_{i}"] for i in idx]))


def _weights(sac) -> dict[str, torch.Tensor]:
    out = {f"actor.{k}": v for k, v in sac.actor.state_dict().items()}
    out.update({f"critic.{k}": v for k, v in sac.critic.state_dict().items()})
    out.update({f"target.{k}": v for k, v in sac.target.state_dict().items()})
    if sac.log_alpha is not None:
        out["log_alpha"] = sac.log_alpha.detach()
    return out


@pytest.mark.parametrize("policy", ["uncertainty", "baseline"])
def test_tiny_run_trains_checkpoints_and_resumes_bit_for_bit(policy, predictor_file, tmp_path):
    from trainers.sac.trainer import Trainer, read_checkpoint, resume, train

    pred = predictor_file if policy == "uncertainty" else None
    whole = train(tiny_config(policy, pred), tmp_path / "whole", progress=False)
    assert whole.finished and whole.episodes_done == 4
    # interrupted twice: by the wall-clock budget after its first episode, then by --episodes
    half = train(tiny_config(policy, pred), tmp_path / "split", max_minutes=0.0, progress=False)
    assert half.episodes_done == 1 and not half.finished
    assert read_checkpoint(tmp_path / "split")["episode"] == 1
    more = resume(tmp_path / "split", episodes=2, progress=False)
    assert more.episodes_done == 2 and more.finished
    rest = resume(tmp_path / "split", episodes=4, progress=False)
    assert rest.finished and rest.episodes_done == 4

    sa = read_checkpoint(tmp_path / "whole")["learner"]
    sb = read_checkpoint(tmp_path / "split")["learner"]
    assert sa["updates"] == sb["updates"] > 20
    for part in ("actor", "critic", "target"):
        assert sa[part].keys() == sb[part].keys()
        for k in sa[part]:
            assert torch.equal(sa[part][k], sb[part][k]), (part, k)
    if policy == "baseline":
        assert torch.equal(sa["log_alpha"], sb["log_alpha"])
    for opt in ("actor_opt", "critic_opt"):
        for k, st in sa[opt]["state"].items():
            assert torch.equal(st["exp_avg_sq"], sb[opt]["state"][k]["exp_avg_sq"])
    # it trained: the weights left their initial values
    fresh = Trainer(tiny_config(policy, pred), tmp_path / "fresh")
    assert not torch.equal(sa["actor"]["trunk.fc1_weight"], fresh.sac.actor.trunk.fc1_weight)
    fresh.close()
    # the logs of the resumed run are those of the uninterrupted one (minus timings)
    rows = [(tmp_path / r / "metrics.csv").read_text().splitlines() for r in ("whole", "split")]
    assert len(rows[0]) == len(rows[1]) == 5
    for ra, rb in zip(rows[0][1:], rows[1][1:]):
        fa, fb = ra.split(","), rb.split(",")
        assert fa[:3] + fa[4:17] == fb[:3] + fb[4:17]      # all but wall_s and the speeds
    lr = [float(r.split(",")[16]) for r in rows[0][1:]]
    assert lr == [1e-3, 1e-3, 1e-4, 1e-4]                  # the drop at lr_drop_episode = 2
    if policy == "uncertainty":                            # alpha follows the decay schedule
        for r in rows[0][1:]:
            f = r.split(",")
            assert float(f[10]) == pytest.approx(max(-0.01, 0.1 - 1e-3 * int(f[2])))
    cfg = json.loads((tmp_path / "split" / "config.json").read_text())
    assert cfg["policy"] == policy and cfg["episodes"] == 4
    assert (tmp_path / "split" / "eval.csv").read_text().count("\n") == 3   # header + 2
    assert list((tmp_path / "split" / "tb").glob("events.out.tfevents.*"))


def test_the_buffer_is_saved_only_when_asked_and_a_resume_without_it_refills_it(tmp_path):
    import inspect

    from trainers.sac.replay import FIELDS, ReplayBuffer
    from trainers.sac.trainer import read_checkpoint, resume, train

    assert not any(resolve_config(p, policy="baseline").save_buffer for p in PRESETS)
    # the size the option's help states: 438 MB per 100k transitions at the default 180 beams
    said = re.search(r"off by default: (\d+) MB per 100k transitions with the default (\d+) "
                     r"beams", " ".join(inspect.getsource(TrainConfig).split()))
    assert said, "the help of save_buffer states the buffer's size"
    buf = ReplayBuffer(1, 3 * int(said.group(2)) + 4)
    per_transition = sum(getattr(buf, f).nbytes for f in FIELDS)
    assert int(said.group(1)) == round(per_transition * 100_000 / 1e6)
    # left at the preset's: no replay_buffer.npz; the resume warns, starts empty and refills
    cfg = tiny_config("baseline", save_buffer=None)
    assert cfg.save_buffer is False
    train(cfg, tmp_path / "run", max_minutes=0.0, progress=False)
    assert not (tmp_path / "run" / "replay_buffer.npz").exists()
    first = read_checkpoint(tmp_path / "run")
    assert first["buffer_saved"] is False and first["episode"] == 1
    with pytest.warns(UserWarning, match="without its replay buffer"):
        done = resume(tmp_path / "run", episodes=3, progress=False)
    assert done.finished and done.episodes_done == 3
    last = read_checkpoint(tmp_path / "run")
    assert last["transitions"] > first["transitions"]
    assert last["learner"]["updates"] > first["learner"]["updates"]
    assert not (tmp_path / "run" / "replay_buffer.npz").exists()
    # the updates wait for the refill: none before learning_starts new transitions are stored
    with open(tmp_path / "run" / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    new = int(rows[1]["transitions"]) - int(first["transitions"])
    made = int(rows[1]["updates"]) - int(first["learner"]["updates"])
    assert new > cfg.learning_starts and 0 < made <= cfg.utd * (new - cfg.learning_starts) + 1


def test_cli_trains_resumes_and_writes_a_usable_policy(predictor_file, tmp_path, capsys):
    from trainers.cli import main
    from trainers.sac.trainer import read_checkpoint, train

    base = [sys.executable, "-m", "trainers.cli", "train"]
    common = ["--scenario", "circle", "--n-robots", "2", "--max-cycles", "15",
              "--env-options", "n_beams", str(N_BEAMS), "radius", "1.0",
              "--batch-size", "8", "--learning-starts", "10", "--random-transitions", "10",
              "--conv-channels", "4", "--fc-sizes", "8", "8", "--eval-every", "1",
              "--eval-episodes", "1", "--torch-threads", "1", "--save-buffer", "True"]
    run = tmp_path / "runs" / "cli"
    first = subprocess.run(base + ["--policy", "uncertainty", "--predictor", str(predictor_file),
                                   "--out", str(tmp_path / "runs"), "--no-progress",
                                   "--episodes", "1", "--run-name", "cli"] + common,
                           capture_output=True, text=True, timeout=180)
    assert first.returncode == 0, first.stderr
    assert "1 episodes, finished" in first.stdout
    second = subprocess.run(base + ["--resume", str(run), "--episodes", "2", "--no-progress"],
                            capture_output=True, text=True, timeout=180)
    assert second.returncode == 0, second.stderr
    assert (run / "metrics.csv").read_text().count("\n") == 3
    # resumed in another process, the same weights as an uninterrupted run of the same config
    cfg = resolve_config("quick", policy="uncertainty", predictor=str(predictor_file),
                         scenario="circle", n_robots=2, max_cycles=15,
                         env_options={"n_beams": N_BEAMS, "radius": 1.0}, batch_size=8,
                         learning_starts=10, random_transitions=10, conv_channels=4,
                         fc_sizes=(8, 8), eval_every=1, eval_episodes=1, torch_threads=1,
                         episodes=2, save_buffer=True)
    saved = TrainConfig.from_json(json.loads((run / "config.json").read_text()))
    # config.json holds the precision that --precision auto resolved to on this machine
    from trainers.common.hardware import resolve_precision

    resolved = resolve_precision("auto", torch.device("cpu"))
    assert saved == dataclasses.replace(cfg, precision=resolved)
    train(cfg, tmp_path / "whole", progress=False)
    sa = read_checkpoint(tmp_path / "whole")["learner"]
    sb = read_checkpoint(run)["learner"]
    assert sa["updates"] == sb["updates"] > 0
    for part in ("actor", "critic", "target"):
        for k in sa[part]:
            assert torch.equal(sa[part][k], sb[part][k]), (part, k)
    import uncertain_crowd
    from policies.learned import LearnedPolicy
    from trainers.evaluation.episodes import run_episode

    policy = LearnedPolicy.load(run / "policy.pt")
    env = uncertain_crowd.parallel_env(scenario="circle", n_robots=2, n_beams=N_BEAMS,
                                       max_cycles=5)
    assert len(run_episode(env, policy, seed=1).robots) == 2
    # --resume with options that would change the run is refused
    with pytest.raises(SystemExit, match="^2$"):  # one line, exit status 2
        main(["train", "--resume", str(run), "--batch-size", "4"])
    assert re.search("error: --resume.*only --episodes.*--batch-size", capsys.readouterr().err)
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--help"])
    assert exit_info.value.code == 0
    helptext = capsys.readouterr().out
    for option in ("--policy", "--preset", "--predictor", "--resume", "--utd", "--v-decay",
                   "--save-buffer", "--torch-threads", "--max-minutes"):
        assert option in helptext


# ------------------------------------------------------------------------------------ errors
def test_bad_input_gives_clear_errors(predictor_file, tmp_path, capsys):
    from trainers.sac.trainer import Trainer, read_checkpoint, resume

    with pytest.raises(ValueError, match="unknown preset 'fast'; valid presets: .*'quick'"):
        resolve_config("fast", policy="baseline")
    with pytest.raises(ValueError, match="needs --predictor"):
        resolve_config("quick", policy="uncertainty")
    with pytest.raises(ValueError, match="unknown policy 'ppo'"):
        resolve_config("quick", policy="ppo")
    with pytest.raises(ValueError, match="utd"):
        resolve_config("quick", policy="baseline", utd=0.0)
    # a predictor trained for other beams than the env's
    cfg = tiny_config("uncertainty", predictor_file, env_options={"n_beams": 180})
    with pytest.raises(ValueError, match=f"trained for {N_BEAMS} beams, the env has 180"):
        Trainer(cfg, tmp_path / "beams")
    # corrupt and foreign checkpoints
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "checkpoint.pt").write_bytes(b"\x00garbage")
    with pytest.raises(ValueError, match="corrupt or not a torch file"):
        resume(bad)
    torch.save({"format": "something/else"}, bad / "checkpoint.pt")
    with pytest.raises(ValueError, match="not a SAC training checkpoint"):
        read_checkpoint(bad)
    with pytest.raises(ValueError, match="no checkpoint at"):
        resume(tmp_path / "nothing")
    from trainers.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--policy", "baseline", "--preset", "fast"])
    assert exit_info.value.code != 0
    err = capsys.readouterr().err
    assert "fast" in err and "quick" in err


def test_uncertainty_runs_log_the_probe_and_keep_its_states_across_resume(
        predictor_file, tmp_path, monkeypatch):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    import trainers.sac.trainer as train_sac
    from trainers.sac.trainer import read_checkpoint, resume, train

    monkeypatch.setattr(train_sac, "PROBE_STATES", 16)
    train(tiny_config("uncertainty", predictor_file), tmp_path / "whole", progress=False)
    train(tiny_config("uncertainty", predictor_file), tmp_path / "split", max_minutes=0.0,
          progress=False)
    resume(tmp_path / "split", progress=False)
    states = [read_checkpoint(tmp_path / r)["probe_states"] for r in ("whole", "split")]
    assert states[0].shape == (16, 3 * N_BEAMS + 4)
    assert torch.equal(states[0], states[1])            # drawn once, the same after a resume
    acc = EventAccumulator(str(tmp_path / "whole" / "tb")).Reload()
    tags = set(acc.Tags()["scalars"])
    assert {"sensitivity/speed_change", "sensitivity/mean_v_c0",
            "sensitivity/mean_v_c2"} <= tags
    v0 = [e.value for e in acc.Scalars("sensitivity/mean_v_c0")]
    assert len(v0) == 2 and all(0.0 <= v <= 1.0 for v in v0)   # at episodes 2 and 4 (eval_every)


def test_best_policy_is_the_actor_of_the_best_evaluation_so_far(tmp_path, monkeypatch):
    from policies.learned import load_policy
    from trainers.sac.trainer import Trainer, read_checkpoint

    rates = iter([0.5, 0.8, 0.3, 0.8])   # episodes 1..4 (eval_every 1): best at 2, tie at 4
    seen = {}

    def fake_evaluate(self):
        seen[self.episode] = {k: v.clone() for k, v in self.sac.actor.state_dict().items()}
        return {"robot_episodes": 3, "success_rate": next(rates), "collision_rate": 0.0,
                "stuck_rate": 0.0, "reward": 0.0, "time_to_goal_s": 1.0}

    monkeypatch.setattr(Trainer, "evaluate", fake_evaluate)
    cfg = tiny_config("baseline", eval_every=1, learning_starts=10, random_transitions=10)
    trainer = Trainer(cfg, tmp_path / "run")
    trainer.run(progress=False)
    trainer.close()
    best = torch.load(tmp_path / "run" / "best_policy.pt", weights_only=False)
    assert best["info"]["episode"] == 4 and best["info"]["last_eval"]["success_rate"] == 0.8
    actor, _ = load_policy(tmp_path / "run" / "best_policy.pt")
    for k, v in actor.state_dict().items():      # the weights evaluated at episode 4
        assert torch.equal(v, seen[4][k])
    assert not all(torch.equal(seen[2][k], seen[4][k]) for k in seen[4])   # it trained between
    assert read_checkpoint(tmp_path / "run")["best_eval"]["episode"] == 4


def test_heading_shaping_reaches_the_envs_and_defaults_to_the_papers_reward(tmp_path):
    import dataclasses

    from trainers.sac.trainer import Trainer

    assert resolve_config("paper", policy="baseline").heading_shaping == 0.0
    cfg = tiny_config("baseline", heading_shaping=0.5)
    assert cfg.env_spec().options() == {"n_beams": N_BEAMS, "radius": 1.2, "heading_shaping": 0.5}
    assert cfg.env_spec("sensor_malfunction").options() == {"n_beams": N_BEAMS,
                                                            "heading_shaping": 0.5}
    trainer = Trainer(cfg, tmp_path / "run")
    assert trainer.env.unwrapped.heading_shaping == 0.5
    trainer.close()
    # without it, the env gets no such option (the paper's reward)
    plain = tiny_config("baseline", heading_shaping=0.0)
    assert "heading_shaping" not in plain.env_spec().options()
    assert tiny_config("baseline").heading_shaping == 0.5  # the quick preset's
    # a config written before the option trained with the paper's reward
    old = {k: v for k, v in dataclasses.asdict(cfg).items() if k != "heading_shaping"}
    assert TrainConfig.from_json(old).heading_shaping == 0.0
    with pytest.raises(ValueError, match="--heading-shaping, not in --env-options"):
        tiny_config("baseline", env_options={"n_beams": N_BEAMS, "heading_shaping": 0.5})
    with pytest.raises(ValueError, match=r"heading_shaping must be .* got -1"):
        tiny_config("baseline", heading_shaping=-1.0)

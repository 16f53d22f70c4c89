"""--device and --precision: resolution, bf16 detection against /proc/cpuinfo, and that bf16
autocast changes the SAC update by no more than bf16 precision (trainers.common.hardware)."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import pytest
import torch

from policies.actors import GaussianActor, UncertaintyAwareActor
from policies.critics import TwinQCritic
from policies.layouts import uncertainty_layout
from trainers.common import hardware
from trainers.common.hardware import cpu_has_bf16, resolve_device, resolve_precision
from trainers.sac.config import TrainConfig, resolve_config
from trainers.sac.learner import SoftActorCritic
from trainers.sac.replay import ReplayBuffer
from trainers.sac.schedules import TemperatureSchedule

N_BEAMS = 24


def test_device_names_resolve_and_bad_ones_are_named(monkeypatch):
    assert resolve_device("cpu") == torch.device("cpu")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert resolve_device("auto") == torch.device("cpu")
    with pytest.raises(ValueError, match=r"device 'cuda' asked for.*sees no CUDA GPU"):
        resolve_device("cuda")
    with pytest.raises(ValueError, match=r"unknown device 'gpu'; valid devices: \['auto', "
                                         r"'cpu', 'cuda'\]"):
        resolve_device("gpu")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    assert resolve_device("auto") == torch.device("cuda")


def test_auto_precision_is_bf16_only_on_a_cpu_with_bf16_units(monkeypatch):
    cpu, cuda = torch.device("cpu"), torch.device("cuda")
    monkeypatch.setattr(hardware, "cpu_has_bf16", lambda: True)
    assert resolve_precision("auto", cpu) == "bf16"
    assert resolve_precision("auto", cuda) == "fp32"
    monkeypatch.setattr(hardware, "cpu_has_bf16", lambda: False)
    assert resolve_precision("auto", cpu) == "fp32"
    assert resolve_precision("bf16", cpu) == "bf16"        # asked for: honoured (emulated)
    assert resolve_precision("fp32", cpu) == "fp32"
    with pytest.raises(ValueError, match=r"unknown precision 'fp16'; valid precisions: "
                                         r"\['auto', 'fp32', 'bf16'\]"):
        resolve_precision("fp16", cpu)


def test_bf16_detection_agrees_with_the_kernel_cpu_flags():
    cpuinfo = Path("/proc/cpuinfo")
    if not cpuinfo.exists():  # the reference below is Linux's; elsewhere torch's word stands
        pytest.skip("no /proc/cpuinfo on this OS")
    flags = set(re.search(r"^flags\s*:(.*)$", cpuinfo.read_text(), re.M).group(1).split())
    assert cpu_has_bf16() == bool(flags & {"avx512_bf16", "amx_bf16"})


def _nets(kind: str):
    g = torch.Generator().manual_seed(3)
    if kind == "uncertainty":
        actor = UncertaintyAwareActor(n_beams=N_BEAMS, sigma_lo=0.02, sigma_hi=0.3,
                                      conv_channels=8, fc_sizes=(32, 16), generator=g)
    else:
        actor = GaussianActor(n_beams=N_BEAMS, conv_channels=8, fc_sizes=(32, 16), generator=g)
    return actor, TwinQCritic.for_actor(actor, generator=g)


def _batch(actor, n: int = 64) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(11)
    obs = 4.0 * torch.rand(n, actor.obs_dim, generator=g)
    if isinstance(actor, UncertaintyAwareActor):
        obs[:, uncertainty_layout(N_BEAMS)["uncertainty"]] *= 0.1
    return {"obs": obs, "action": torch.rand(n, 2, generator=g) * torch.tensor([1.0, 2.0])
            - torch.tensor([0.0, 1.0]), "reward": torch.randn(n, generator=g),
            "next_obs": obs.roll(1, 0), "terminated": (torch.rand(n, generator=g) < 0.1).float()}


@pytest.mark.parametrize("kind", ["uncertainty", "baseline"])
def test_bf16_autocast_changes_the_update_by_bf16_precision_only(kind):
    actor, critic = _nets(kind)
    schedule = TemperatureSchedule() if kind == "uncertainty" else None
    runs = {}
    for precision in ("fp32", "bf16"):
        sac = SoftActorCritic(copy.deepcopy(actor), copy.deepcopy(critic), schedule,
                              precision=precision)
        stats = sac.update(_batch(actor), torch.Generator().manual_seed(5))
        runs[precision] = (sac, stats)
    (f32, s32), (b16, s16) = runs["fp32"], runs["bf16"]
    # weights, optimiser state and losses stay fp32 under autocast
    assert all(p.dtype == torch.float32 for p in b16.actor.parameters())
    assert all(p.dtype == torch.float32 for p in b16.critic.parameters())
    # the losses agree to bf16's precision (8 bits of mantissa: relative error ~ 2^-8 per
    # rounding, a few percent after the convolutions and FC layers), not exactly
    for key in ("losses/critic", "losses/actor", "losses/q_mean"):
        assert s16[key] == pytest.approx(s32[key], rel=0.05, abs=0.02), key
    assert s16["losses/critic"] != s32["losses/critic"]      # bf16 really ran
    # the parameter change of one Adam step goes the same way: Adam's first step moves each
    # weight by ~lr * sign(grad), so the two steps must agree in sign for most weights
    before = dict(critic.named_parameters())
    agree = total = 0
    for name, p16 in b16.critic.named_parameters():
        d16 = p16.detach() - before[name].detach()
        d32 = dict(f32.critic.named_parameters())[name].detach() - before[name].detach()
        moved = d32.abs() > 1e-6
        agree += int((torch.sign(d16[moved]) == torch.sign(d32[moved])).sum())
        total += int(moved.sum())
    assert total > 100 and agree / total > 0.9


def test_bad_precision_of_the_learner_is_named():
    actor, critic = _nets("baseline")
    with pytest.raises(ValueError, match=r"unknown precision 'half'; valid precisions: "
                                         r"\['fp32', 'bf16'\]"):
        SoftActorCritic(actor, critic, precision="half")


def test_config_validates_device_and_precision_and_reads_old_configs():
    with pytest.raises(ValueError, match=r"unknown device 'tpu'"):
        resolve_config("quick", policy="baseline", device="tpu")
    with pytest.raises(ValueError, match=r"unknown precision 'int8'"):
        resolve_config("quick", policy="baseline", precision="int8")
    old = resolve_config("quick", policy="baseline").to_json()
    del old["precision"], old["device"]
    for flag, precision in ((False, "fp32"), (True, "bf16")):
        cfg = TrainConfig.from_json({**old, "autocast_bf16": flag})  # written before --precision
        assert (cfg.precision, cfg.device) == (precision, "auto")


def test_a_run_saves_the_resolved_precision(tmp_path, monkeypatch):
    from trainers.sac.trainer import Trainer

    monkeypatch.setattr(hardware, "cpu_has_bf16", lambda: True)
    cfg = resolve_config("quick", policy="baseline", scenario="circle", n_robots=2,
                         max_cycles=5, episodes=1, env_options={"n_beams": N_BEAMS},
                         conv_channels=4, fc_sizes=(8, 8), device="cpu", eval_episodes=0)
    assert cfg.precision == "auto"
    trainer = Trainer(cfg, tmp_path / "run")
    trainer.close()
    saved = json.loads((tmp_path / "run" / "config.json").read_text())
    assert (saved["precision"], saved["device"]) == ("bf16", "cpu")
    assert trainer.sac.precision == "bf16"


def test_replay_batches_on_the_cpu_are_the_same_as_before():
    import numpy as np

    buf = ReplayBuffer(50, 3)
    rng = np.random.default_rng(0)
    buf.add(rng.random((20, 3), np.float32), rng.random((20, 2), np.float32),
            rng.random(20, np.float32), rng.random((20, 3), np.float32), np.zeros(20, np.float32),
            np.arange(20), 0)
    a = buf.sample(8, np.random.default_rng(1))
    b = buf.sample(8, np.random.default_rng(1), "cpu")
    i = np.random.default_rng(1).integers(0, 20, 8)
    for k in a:
        assert torch.equal(a[k], b[k]) and a[k].device.type == "cpu"
    assert torch.equal(a["obs"], torch.from_numpy(buf.obs[i]))

"""Writing files whole or not at all (policies.atomic_io) and the one checkpoint writer
(policies.checkpoint_io.save_checkpoint) that policy files, predictor checkpoints and training
checkpoints go through."""

from __future__ import annotations

import platform

import numpy as np
import pytest
import torch

import uncertain_crowd
from policies.atomic_io import atomic_open, library_versions, write_text_atomic
from policies.checkpoint_io import load_checked, save_checkpoint


def test_a_checkpoint_is_written_whole_and_read_back(tmp_path):
    ckpt = {"format": "demo", "version": 1, "w": torch.arange(4.0)}
    path = save_checkpoint(ckpt, tmp_path / "new" / "c.pt")  # the folder is made
    back = load_checked(path, "checkpoint", "demo", "a demo", version=1)
    assert torch.equal(back["w"], ckpt["w"])
    assert sorted(p.name for p in path.parent.iterdir()) == ["c.pt"]  # no temporary left


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = write_text_atomic(tmp_path / "a.txt", "old")
    with pytest.raises(RuntimeError), atomic_open(path) as f:
        f.write("half")
        raise RuntimeError("killed mid-write")
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]
    with pytest.raises((AttributeError, TypeError)):  # an object torch cannot pickle
        save_checkpoint({"format": "demo", "f": lambda: 0}, tmp_path / "a.txt")
    assert path.read_text() == "old"


def test_library_versions_name_the_software_that_wrote_a_file():
    v = library_versions()
    assert v["uncertain_crowd"] == uncertain_crowd.__version__
    assert v["numpy"] == np.__version__ and v["python"] == platform.python_version()
    assert v["torch"] == str(torch.__version__)  # torch is loaded here


def test_policy_and_predictor_files_record_the_same_versions(tmp_path):
    from policies.actors import GaussianActor
    from policies.learned import save_policy
    from policies.predictor import UncertaintyPredictor

    p = UncertaintyPredictor(n_beams=12, hidden_size=4).save(tmp_path / "p.pt")
    a = save_policy(tmp_path / "a.pt", GaussianActor(12, conv_channels=2, fc_sizes=(4, 4)))
    for path in (p, a):
        assert torch.load(path, weights_only=True)["versions"] == library_versions()

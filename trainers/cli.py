"""The ``uncertain-crowd`` command line: one program, one subcommand per job.

The jobs, in the order a reproduction runs them: ``scenarios`` lists the scenes and their options;
``rollout`` animates a controller in one; ``collect``, ``train-predictor`` and ``eval-predictor``
make the uncertainty predictor; ``train`` trains a shared SAC policy and ``evaluate`` measures it
(under a sensor malfunction with ``--effective-fov-deg``); ``probe`` measures how its actions
follow the uncertainty; ``detect-faults`` measures the per-beam fault evidence; ``study`` trains
and evaluates variants over training seeds; ``reproduce`` runs the paper's section V.
``uncertain-crowd <command> --help`` explains every option. A bad argument, a missing or corrupt
file, or a run folder in use ends the command with one line, ``error: ...``, and exit status 2; set
UNCERTAIN_CROWD_DEBUG=1 for the traceback. Ctrl-C or SIGTERM stops a command with one line saying
what it keeps and the exact command that continues it, and exit status 130 (``train`` says which
episode it keeps).
"""

from __future__ import annotations

import importlib
import os
import shlex
import sys

import tyro

from trainers.common.interruption import terminate_as_interrupt
from trainers.common.run_lock import RunFolderLocked
from trainers.common.scenario_listing import ScenariosArgs
from trainers.evaluation.evaluate import EvaluateArgs
from trainers.evaluation.fault_detection import DetectFaultsArgs
from trainers.evaluation.probe import ProbeArgs
from trainers.evaluation.rollout_command import RolloutArgs
from trainers.predictor.collect import CollectArgs
from trainers.predictor.config import EvalPredictorArgs, TrainPredictorArgs
from trainers.reproduce.runner import ReproduceArgs
from trainers.sac.config import TrainArgs
from trainers.study.config import StudyArgs

# command name -> (its options, the module whose main(options) runs it; imported when it runs)
COMMANDS: dict[str, tuple[type, str]] = {
    "rollout": (RolloutArgs, "trainers.evaluation.rollout_command"),
    "probe": (ProbeArgs, "trainers.evaluation.probe"),
    "collect": (CollectArgs, "trainers.predictor.collect"),
    "train-predictor": (TrainPredictorArgs, "trainers.predictor.train"),
    "eval-predictor": (EvalPredictorArgs, "trainers.predictor.evaluate"),
    "train": (TrainArgs, "trainers.sac.command"),
    "evaluate": (EvaluateArgs, "trainers.evaluation.evaluate"),
    "reproduce": (ReproduceArgs, "trainers.reproduce.runner"),
    "study": (StudyArgs, "trainers.study.runner"),
    "detect-faults": (DetectFaultsArgs, "trainers.evaluation.fault_detection"),
    "scenarios": (ScenariosArgs, "trainers.common.scenario_listing"),
}
# what a command needs in its environment before torch is first imported: OpenMP threads that
# spin between the SAC updates steal the env's core, so they sleep
ENVIRONMENT = {"train": {"OMP_WAIT_POLICY": "PASSIVE"}, "study": {"OMP_WAIT_POLICY": "PASSIVE"}}
#: what a user's input can cause (a bad value, a missing or corrupt file, a folder in use): one
#: line and exit status 2 instead of a traceback, unless DEBUG_VARIABLE is set
USER_ERRORS = (ValueError, FileNotFoundError, NotADirectoryError, IsADirectoryError,
               RunFolderLocked)
DEBUG_VARIABLE = "UNCERTAIN_CROWD_DEBUG"
#: what a command stopped by Ctrl-C or SIGTERM keeps (``train`` says it itself); each of these
#: continues when the same command is run again (with RESUME_FLAG's flag added)
KEEPS = {
    "study": "the study folder keeps every finished training, probe and cell, and each "
             "unfinished training its last checkpoint",
    "collect": "the dataset folder keeps every finished shard",
    "detect-faults": "the output folder keeps every finished cell",
    "train-predictor": "the output folder keeps the last finished epoch",
}
RESUME_FLAG = {"train-predictor": "--resume"}


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``uncertain-crowd`` console script."""
    args = tyro.extras.subcommand_cli_from_dict(
        {name: cls for name, (cls, _) in COMMANDS.items()}, args=argv, description=__doc__)
    for name, (cls, module) in COMMANDS.items():
        if isinstance(args, cls):
            for key, value in ENVIRONMENT.get(name, {}).items():
                os.environ.setdefault(key, value)
            try:
                with terminate_as_interrupt():
                    importlib.import_module(module).main(args)
            except KeyboardInterrupt:  # train says what it keeps itself (SystemExit 130)
                said = list(sys.argv[1:] if argv is None else argv)
                if name in RESUME_FLAG and RESUME_FLAG[name] not in said:
                    said.append(RESUME_FLAG[name])
                kept = KEEPS.get(name, "what it wrote so far may be incomplete")
                print(f"\ninterrupted: {kept}; continue with: uncertain-crowd "
                      f"{shlex.join(said)}", file=sys.stderr)
                raise SystemExit(130) from None
            except USER_ERRORS as err:
                if os.environ.get(DEBUG_VARIABLE):
                    raise
                print("error: " + " ".join(str(err).split()), file=sys.stderr)
                raise SystemExit(2) from None
            return


if __name__ == "__main__":
    main()

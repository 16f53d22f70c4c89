"""One variant of a study folder against one of another (e.g. a variant trained on the paper's
set in one folder and on the broad set in another), group by group, with the study's own
statistics (:mod:`trainers.study.few_seeds`): rliable's IQM with its stratified-bootstrap
interval for each side, and the probability of improvement P(B > A) with its interval.

The groups are the study report's (:func:`~trainers.study.few_seeds.groups`) for the cells of
the ten-seed study's command: the full FOV, every malfunction at 90 and 60 deg, the
generalisation set at 90 deg healthy and under each of its malfunctions.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from trainers.study.config import VARIANTS, StudyArgs
from trainers.study.data import gather
from trainers.study.few_seeds import groups, improvement, iqm, scores

#: the effective FOVs of the compared studies' malfunction cells
COMPARED_FOVS = (90.0, 60.0)


def _check(folder: Path, variant: str) -> None:
    if variant not in VARIANTS:
        raise ValueError(f"unknown study variant {variant!r}; variants: {sorted(VARIANTS)}")
    if not Path(folder).is_dir():
        raise ValueError(f"no study folder {str(folder)!r}")


def _side(folder: Path, variant: str, seeds: tuple[int, ...]) -> tuple[dict[str, Any], StudyArgs]:
    _check(folder, variant)
    args = StudyArgs(out=Path(folder), variants=(variant,), seeds=seeds, fovs_deg=COMPARED_FOVS,
                     behaviours=())
    return gather(args), args


def _matrix(data: dict[str, Any], side: tuple[Path, str], seeds: tuple[int, ...], group: str,
            cells: list[str]) -> Any:
    """:func:`~trainers.study.few_seeds.scores` of one side, or a ``ValueError`` naming the
    group, the variant and the folder when a cell is missing."""
    m = scores(data, side[1], seeds, cells)
    if m is None:
        raise ValueError(f"{group}: a cell of {side[1]} in {str(side[0])!r} is missing for "
                         f"seeds {list(seeds)}")
    return m


def finished_seeds(folder: Path, variant: str) -> tuple[int, ...]:
    """The training seeds of ``variant`` in ``folder`` that have every compared cell."""
    _check(folder, variant)  # before the folder is listed
    tails = (r.name.removeprefix(f"{variant}-seed") for r in Path(folder).glob(f"{variant}-seed*"))
    seeds = tuple(sorted(int(t) for t in tails if t.isdigit()))
    data, args = _side(folder, variant, seeds)
    return tuple(s for s in seeds
                 if all(scores(data, variant, (s,), c) is not None for c in groups(args).values()))


def shared_seeds(a: tuple[Path, str], b: tuple[Path, str]) -> tuple[int, ...]:
    """The seeds that both (folder, variant) sides have finished."""
    return tuple(sorted(set(finished_seeds(*a)) & set(finished_seeds(*b))))


def comparison(a: tuple[Path, str], b: tuple[Path, str], seeds: tuple[int, ...]
               ) -> list[tuple[str, tuple[float, float, float], tuple[float, float, float],
                               tuple[float, float, float]]]:
    """Per group: (name, A's IQM, B's IQM, P(B > A)), each an (estimate, low, high) triple.

    ``a``, ``b``: (study folder, variant). A cell missing for one of ``seeds`` is a
    ``ValueError`` naming the group, the variant and the folder."""
    (da, args), (db, _) = _side(*a, seeds), _side(*b, seeds)
    rows = []
    for name, cells in groups(args).items():
        ma, mb = _matrix(da, a, seeds, name, cells), _matrix(db, b, seeds, name, cells)
        rows.append((name, iqm(ma), iqm(mb), improvement(mb, ma)))
    return rows


def seed_means(side: tuple[Path, str], seeds: tuple[int, ...], group: str) -> list[float]:
    """Each seed's mean success over the cells of ``group`` (a name of
    :func:`~trainers.study.few_seeds.groups`), in [0, 1]."""
    data, args = _side(*side, seeds)
    cells = groups(args)
    if group not in cells:
        raise ValueError(f"unknown group {group!r}; groups: {list(cells)}")
    return [float(x) for x in _matrix(data, side, seeds, group, cells[group]).mean(axis=1)]


__all__ = ["COMPARED_FOVS", "comparison", "finished_seeds", "seed_means", "shared_seeds"]

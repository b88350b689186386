"""The one split of recorded runs into training, validation, evaluation and preparation data.

Every stage that learns or plans from runs (``average``, ``costmaps``, ``forecaster``, ``rl``,
``fleet``) asks :meth:`Split.role` and nothing else. Roles, by layout and simulation seed:

- ``test``: the seed is a test seed. Evaluations replay these runs (forecaster test sets, the
  RL held-out groups, the fleet recordings); they never reach a model, an average heatmap, a
  node set or a cost map.
- ``prep``: a held-out layout's run of a non-test seed. No model ever trains or validates on a
  held-out layout; these runs only prepare it for operation (its average heatmap and cost
  map), as a factory would simulate a new layout before running robots in it.
- ``val``: a training layout's run of a validation seed: model selection (early stopping, the
  RL curriculum's promotion). Selection replays it, so it is no planning input either.
- ``train``: a training layout's run of a training seed: model weights, normalisers, node sets,
  average heatmaps and cost maps.

A seed in none of the lists has no role (``None``): the run is used by nothing. Worker counts
are not part of the split: each stage filters the counts it uses.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal, Protocol, TypeVar

from heatfleet.errors import ConfigError

Role = Literal["train", "val", "test", "prep"]

#: The roles whose runs may feed a planning input (average heatmaps, cost maps).
PLANNING_ROLES: frozenset[Role] = frozenset({"train", "prep"})


class RunKey(Protocol):
    """What the split reads of a run: its layout and its simulation seed."""

    @property
    def layout_id(self) -> str: ...

    @property
    def seed(self) -> int: ...


R = TypeVar("R", bound=RunKey)


@dataclass(frozen=True)
class Split:
    """Whole runs by simulation seed, whole layouts held out (see the module docstring).

    Attributes:
        train_seeds: seeds of the training runs.
        val_seeds: seeds of the validation runs.
        test_seeds: seeds of the evaluated runs, on every layout (the fleet's recordings too).
        test_layouts: layouts no model trains or validates on.
    """

    train_seeds: tuple[int, ...]
    val_seeds: tuple[int, ...]
    test_seeds: tuple[int, ...]
    test_layouts: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        lists = {
            "train_seeds": self.train_seeds,
            "val_seeds": self.val_seeds,
            "test_seeds": self.test_seeds,
        }
        names = list(lists)
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                both = set(lists[a]) & set(lists[b])
                if both:
                    raise ValueError(f"seeds {sorted(both)} are in both {a} and {b}")

    def role(self, run: RunKey) -> Role | None:
        """The run's role, or None when its seed is in no list."""
        if run.seed in self.test_seeds:
            return "test"
        if run.seed not in self.train_seeds and run.seed not in self.val_seeds:
            return None
        if run.layout_id in self.test_layouts:
            return "prep"
        return "train" if run.seed in self.train_seeds else "val"

    def planning_input(self, run: RunKey) -> bool:
        """Whether the run may feed an average heatmap or a cost map."""
        return self.role(run) in PLANNING_ROLES

    def select(self, runs: Iterable[R], *roles: Role) -> list[R]:
        """The runs whose role is one of ``roles``, in their order."""
        return [r for r in runs if self.role(r) in roles]

    def check_layouts(self, known: Iterable[str], what: str) -> None:
        """Refuse held-out layouts that are not among ``known`` (a typo would silently make the
        intended layout a training layout), or a split that holds out every layout.

        Args:
            known: the layout ids the stage has (``what`` says where they come from).

        Raises:
            ConfigError: naming ``split.test_layouts``.
        """
        ids = sorted(set(known))
        unknown = [k for k in self.test_layouts if k not in ids]
        if unknown:
            raise ConfigError(
                f"split.test_layouts names {unknown}, which are not among the {what} (known: {ids})"
            )
        if ids and all(k in self.test_layouts for k in ids):
            raise ConfigError(f"split.test_layouts holds out every layout of the {what}")

    @property
    def seeds(self) -> tuple[int, ...]:
        """Every seed with a role."""
        return self.train_seeds + self.val_seeds + self.test_seeds

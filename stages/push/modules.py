"""The module library of the self-extending learner: one forward model per known context.

Each module is a product-of-experts predictor (#4's `multi_expert`) with the pushes it learned
from, so that it can be refined by refitting when a new push of its context arrives (a
conditional KDE learns by keeping its samples). A new module starts from what transfers between
objects: its local contact and shape experts also learn from the pushes of the modules it is
initialised from, its global expert only from the new object's own pushes, which are the part
that is one object's motion. Which modules those are is the learner's choice (the most probable
one for the new object's pushes), since contacts transfer only between objects that move alike:
a cylinder's rolling contacts mislead a flat-faced wedge's module.
The library is kept in a run folder as one joblib file per module and an index, written
atomically.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import joblib

from schemas.errors import InputError
from stages.common.atomic import AtomicFile
from stages.push.experts import ExpertPredictor
from stages.push.trials import PushTrial

INDEX = "library.json"


@dataclass
class Module:
    """One context's forward model and what it learned from.

    Attributes:
        name: the context's name: an object's for a trained module, `new-K` for a created one.
        predictor: the fitted product of experts.
        trials: the pushes its global expert learned from.
        transfer: the pushes of other contexts its local and shape experts also learned from
            (empty for a module trained on a known object).
        origin: "trained" (the library's start) or "created" (added by the learner).
        sources: the names of the modules whose pushes are `transfer`.
    """

    name: str
    predictor: ExpertPredictor
    trials: list[PushTrial]
    transfer: list[PushTrial] = field(default_factory=list)
    origin: str = "trained"
    sources: tuple[str, ...] = ()

    def refined(self, trials: list[PushTrial]) -> "Module":
        """The module refitted with more pushes of its context, with the bandwidths it has."""
        trials = [*self.trials, *trials]
        return Module(self.name, fit_predictor(trials, self.transfer, settled(self.predictor)), trials,
                      self.transfer, self.origin, self.sources)


def settled(predictor: ExpertPredictor) -> dict:
    """A fitted predictor's parameters with the bandwidth factors its fit chose, searched no more:
    what a refit of it, or a module transferring from it, learns with. A module's bandwidths are
    chosen once, on its known context's pushes; a visit's few pushes could not support a search."""
    return {**predictor.get_params(), "bandwidth_search": "none", "bandwidth_factors": predictor.bandwidth_factors_}


def fit_predictor(trials: list[PushTrial], transfer: list[PushTrial] = (), params: dict | None = None
                  ) -> ExpertPredictor:
    """A multi-expert predictor fitted on `trials`, its local and shape experts also on `transfer`."""
    return ExpertPredictor(**(params or {})).fit(trials, transfer_trials=transfer)


def train_module(name: str, trials: list[PushTrial], params: dict | None = None) -> Module:
    """A module of a known context, trained on its pushes alone."""
    if not trials:
        raise ValueError(f"module '{name}' needs at least one push to learn from")
    return Module(name, fit_predictor(trials, (), params), list(trials))


def transferred_module(name: str, trials: list[PushTrial], sources: list[Module], params: dict | None = None
                       ) -> Module:
    """A new context's module: global expert from its own pushes, local and shape experts also
    from every push of the `sources` modules (their own, not what they transferred in turn), with
    the first source's bandwidths (`settled`)."""
    if not sources:
        raise ValueError(f"module '{name}' needs at least one module to transfer from")
    transfer = [trial for module in sources for trial in module.trials]
    params = {**(params or {}), "bandwidth_search": "none",
              "bandwidth_factors": sources[0].predictor.bandwidth_factors_}
    return Module(name, fit_predictor(trials, transfer, params), list(trials), transfer, "created",
                  tuple(m.name for m in sources))


def save_library(modules: list[Module], folder: Path) -> list[Path]:
    """Each module as `folder/NAME.joblib`, then the index naming them in order."""
    paths = []
    for module in modules:
        path = folder / f"{module.name}.joblib"
        with AtomicFile(path) as out:
            joblib.dump(module, out.file)
        paths.append(path)
    index = {"modules": [{"name": m.name, "origin": m.origin, "pushes": len(m.trials),
                          "transferred_from": list(m.sources)} for m in modules]}
    with AtomicFile(folder / INDEX) as out:
        out.file.write(json.dumps(index, indent=2).encode())
    return paths


def load_library(folder: Path) -> list[Module]:
    """The modules a `save_library` folder holds, in their order.

    Raises:
        InputError: no index, or a module the index names that is missing or not a module.
    """
    index_path = Path(folder) / INDEX
    if not index_path.is_file():
        raise InputError("no module library here (its index is missing)", source=index_path, field="modules")
    modules = []
    for entry in json.loads(index_path.read_text())["modules"]:
        path = Path(folder) / f"{entry['name']}.joblib"
        if not path.is_file():
            raise InputError(f"module '{entry['name']}' is missing", source=path, field="modules")
        module = joblib.load(path)
        if not isinstance(module, Module):
            raise InputError(f"not a module but {type(module).__name__}", source=path, field="modules")
        modules.append(module)
    return modules

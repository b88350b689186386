"""dvc.yaml declares every input of its stages: each stage's import closure is in its deps.

A stage runs ``python pipeline/<stage>.py``, which imports ``heatfleet.tasks.runner`` and, through
:func:`heatfleet.tasks.get_task`, ``heatfleet.tasks.<stage>``. The closure follows every
``import`` statement of those modules, function-local ones included (they run when the stage
does), and the packages' ``__init__`` files that importing a module executes.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import yaml

from heatfleet.tasks import STAGES

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"


def module_file(name: str) -> Path | None:
    """The source file of a ``heatfleet`` module or package (None for other modules)."""
    if name != "heatfleet" and not name.startswith("heatfleet."):
        return None
    base = SRC.joinpath(*name.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def imported_modules(path: Path) -> set[str]:
    """Every module an ``import`` statement in ``path`` names (``from a import b`` gives ``a``
    and ``a.b``, since ``b`` may be a submodule)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return out


def with_parents(name: str) -> list[str]:
    """``a.b.c`` → ``a``, ``a.b``, ``a.b.c`` (importing a module runs its packages' inits)."""
    parts = name.split(".")
    return [".".join(parts[: k + 1]) for k in range(len(parts))]


def import_closure(script: Path, extra: list[str]) -> set[Path]:
    """The files of every ``heatfleet`` module ``script`` (and the modules ``extra``) import,
    transitively, with the script itself."""
    files: set[Path] = {script}
    todo = sorted(imported_modules(script)) + extra
    seen: set[str] = set()
    while todo:
        name = todo.pop()
        for mod in with_parents(name):
            if mod in seen:
                continue
            seen.add(mod)
            path = module_file(mod)
            if path is not None and path not in files:
                files.add(path)
                todo.extend(imported_modules(path))
    return files


def covered(path: Path, deps: list[Path]) -> bool:
    """Whether a dep is the file or a folder above it."""
    return any(path == d or d in path.parents for d in deps)


def stages() -> dict[str, dict]:
    return yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]


def test_every_stage_of_the_pipeline_is_in_dvc_yaml() -> None:
    assert sorted(stages()) == sorted(STAGES)


@pytest.mark.parametrize("stage", STAGES)
def test_stage_deps_hold_its_import_closure(stage: str) -> None:
    spec = stages()[stage]
    script = ROOT / spec["cmd"].split()[-1]
    deps = [ROOT / d for d in spec["deps"] if "${" not in d]
    closure = import_closure(script, [f"heatfleet.tasks.{stage}"])
    missing = sorted(str(p.relative_to(ROOT)) for p in closure if not covered(p, deps))
    assert not missing, f"stage {stage}: dvc.yaml deps miss {missing}"


@pytest.mark.parametrize("stage", STAGES)
def test_stage_deps_exist(stage: str) -> None:
    spec = stages()[stage]
    code = [d for d in spec["deps"] if d.startswith(("src/", "pipeline/"))]
    gone = [d for d in code if not (ROOT / d).exists()]
    assert not gone, f"stage {stage}: dvc.yaml deps name missing paths {gone}"


def test_closure_follows_local_imports(tmp_path: Path) -> None:
    script = tmp_path / "s.py"
    script.write_text("def f():\n    from heatfleet.tasks.average import run_average\n")
    closure = import_closure(script, [])
    names = {str(p.relative_to(SRC)) for p in closure if SRC in p.parents}
    assert "heatfleet/tasks/average.py" in names
    assert "heatfleet/heatmap/runs.py" in names  # imported by tasks/average
    assert "heatfleet/__init__.py" in names and "heatfleet/tasks/__init__.py" in names


def test_every_input_lies_inside_the_repository() -> None:
    """No stage reads from beside the clone (a user's clone has no ../shared)."""
    params = yaml.safe_load((ROOT / "params.yaml").read_text())

    def resolve(text: str) -> str:
        while "${" in text:
            start = text.index("${")
            end = text.index("}", start)
            value: object = params
            for part in text[start + 2 : end].split("."):
                assert isinstance(value, dict)
                value = value[part]
            text = text[:start] + str(value) + text[end + 1 :]
        return text

    outside = [
        (stage, dep)
        for stage, spec in stages().items()
        for dep in spec["deps"]
        if ROOT.resolve() not in (ROOT / resolve(dep)).resolve().parents
    ]
    assert not outside, f"deps outside the repository: {outside}"
    for stage, spec in stages().items():
        for dep in spec["deps"]:
            if dep.startswith("${paths.external}"):
                assert (ROOT / resolve(dep)).exists(), f"stage {stage}: {dep} is not carried"

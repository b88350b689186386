"""Atomic output: every file or folder a stage writes appears whole or not at all."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(dst: str | Path, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path beside ``dst``; rename it onto ``dst`` when the block succeeds.

    If the block raises, the temporary file is removed and ``dst`` is left as it was.
    """
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{dst.name}.", suffix=suffix + ".tmp", dir=dst.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600; outputs are for everyone
    try:
        yield tmp_path
        os.replace(tmp_path, dst)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def atomic_dir(dst: str | Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``dst``; swap it in for ``dst`` when the block succeeds.

    An existing ``dst`` is replaced whole. If the block raises, the temporary folder is removed.
    """
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dst.name}.", suffix=".tmp", dir=dst.parent))
    os.chmod(tmp, 0o777 & ~_umask())
    try:
        yield tmp
        if dst.exists():
            old = dst.with_name(f".{dst.name}.old-{os.getpid()}")
            os.replace(dst, old)
            os.replace(tmp, dst)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, dst)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_text_atomic(dst: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8, LF line endings as given) to ``dst`` atomically."""
    with atomic_path(dst) as tmp:
        tmp.write_bytes(text.encode("utf-8"))


def write_json_atomic(dst: str | Path, data: Any) -> None:
    """Write ``data`` as indented, key-sorted JSON to ``dst`` atomically (deterministic bytes)."""
    write_text_atomic(dst, json.dumps(data, indent=2, sort_keys=True) + "\n")


def read_yaml_mapping(path: str | Path, missing_hint: str) -> dict[str, Any]:
    """A YAML file that must hold a mapping; errors name the file (``ConfigError``)."""
    import yaml

    from heatfleet.errors import ConfigError

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: {missing_hint}")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    return data


def write_torch_atomic(dst: str | Path, payload: Any) -> None:
    """``torch.save`` a payload atomically and reproducibly: serialised through memory, because
    a file name would become the archive's root folder (random bytes of the temporary name)."""
    import io

    import torch

    buffer = io.BytesIO()
    torch.save(payload, buffer)
    with atomic_path(dst, suffix=Path(dst).suffix) as tmp:
        tmp.write_bytes(buffer.getvalue())


def read_torch_weights(path: str | Path, what: str) -> Any:
    """``torch.load(path, weights_only=True)`` on the CPU, its failures as one line.

    Args:
        path: the file.
        what: what the file should be, for the message (``a forecaster checkpoint``).

    Raises:
        InputError: naming the file when it is missing, not a torch archive, or holds objects
            that ``weights_only`` refuses to unpickle (torch's multi-paragraph explanation is
            cut to the name of the refused object).
    """
    import pickle
    import re

    import torch

    from heatfleet.errors import InputError

    path = Path(path)
    if not path.is_file():
        raise InputError(path, f"missing: expected {what}")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        found = re.search(r"GLOBAL (\S+)", str(exc))
        held = f"a pickled {found.group(1)}" if found else "pickled objects"
        raise InputError(
            path, f"not {what}: it holds {held}, which weights_only loading refuses"
        ) from None
    except Exception as exc:  # an unreadable archive raises anything from deep in the unpickler
        first = (str(exc).strip().splitlines() or [""])[0][:160]
        raise InputError(
            path, f"not {what}: not a readable torch archive ({type(exc).__name__} {first})"
        ) from None

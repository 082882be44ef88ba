"""Writing files: the atomic write and the one JSON rule every output file follows.

* :func:`atomic_write_bytes` / :func:`atomic_write_text`: write a temp file in the same folder,
  fsync, then rename over the target, so a reader (or an interrupted run) never sees half a file;
  :func:`replacing` is the same for a writer that creates the file itself (sqlite).
* :func:`jsonable` / :func:`dumps_json`: numpy scalars and arrays become plain numbers and lists,
  tuples become lists, and a non-finite float (inf, -inf, nan) becomes ``null``, the one rule for
  infinity in every file the project writes (JSON has no infinity; ``json.dumps`` would write the
  invalid token ``Infinity``).

Files written before this rule may hold the string ``"inf"`` (wsplan's recorded options) or the
token ``Infinity`` (path files' stats); ``json.loads`` reads both (as a string and as a float),
and no reader of those files relies on them being numbers, so old files load unchanged.

Standard library only (numpy is recognised without being imported), so the command line can
write files without paying for numpy.
"""

from __future__ import annotations

import json
import math
import os
import uuid
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator


@contextmanager
def replacing(path: str | os.PathLike) -> Iterator[Path]:
    """A fresh temp path beside ``path``, renamed over ``path`` when the block ends without error.

    For writers that must create the file themselves (sqlite); :func:`atomic_write_bytes` is
    this with a plain write.  The folder is created if missing.  If the block raises (or is
    interrupted), ``path`` keeps its old content and the temp file is removed.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "table.txt"
    >>> with replacing(target) as tmp:
    ...     _ = tmp.write_text("rows")
    >>> target.read_text(), sorted(p.name for p in target.parent.iterdir())
    ('rows', ['table.txt'])
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise output_error(path, exc) from None
    tmp = path.parent / f".{path.name}.{os.getpid()}-{uuid.uuid4().hex[:12]}.tmp"
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        if not {exc.filename, exc.filename2} & {str(tmp), str(path)}:
            raise  # not the output's own failure
        raise output_error(path, exc) from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def output_error(path: str | os.PathLike, exc: OSError) -> Exception:
    """The one-line bad-input error (``scenarios.ScenarioError``) for an output that cannot be
    written: ``"<path>: cannot write (<reason>)"``."""
    from .model import ScenarioError

    return ScenarioError(path, "", f"cannot write ({exc.strerror or exc})")


FIGURE_SUFFIXES = (".png", ".pdf", ".svg")  # what the figures of scenarios.plot are saved as


def check_output(path: str | os.PathLike, option: str, suffixes: tuple[str, ...] = ()) -> Path:
    """Refuse, before any work, an output file that could not be written: a suffix not among
    ``suffixes``, a path that is a folder, a parent that is a file or a folder this process may
    not write into (``scenarios.ScenarioError`` naming ``option``).  Returns the path.

    Examples
    --------
    >>> import tempfile
    >>> folder = tempfile.mkdtemp()
    >>> check_output(folder, "--out")
    Traceback (most recent call last):
    ...
    scenarios.model.ScenarioError: ...: --out: is a folder, not a file
    >>> check_output(f"{folder}/plot.txt", "--plot", (".png", ".svg"))
    Traceback (most recent call last):
    ...
    scenarios.model.ScenarioError: ...plot.txt: --plot: must end in .png or .svg
    """
    from .model import ScenarioError

    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise ScenarioError(path, option, "must end in " + " or ".join(
            [", ".join(suffixes[:-1]), suffixes[-1]] if len(suffixes) > 1 else suffixes))
    if path.is_dir():
        raise ScenarioError(path, option, "is a folder, not a file")
    check_output_folder(path.parent, option, create=False)
    return path


def check_output_folder(path: str | os.PathLike, option: str, create: bool = True) -> Path:
    """The output folder ``path``, created with its parents when ``create``; ``ScenarioError``
    naming ``option`` when it, or the nearest existing folder above it, is a file or cannot be
    written into."""
    from .model import ScenarioError

    path = Path(path)
    existing = next((p for p in (path, *path.parents) if p.exists()), Path("."))
    if not existing.is_dir():
        raise ScenarioError(path, option, "is a file, not a folder" if existing == path
                            else f"{existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ScenarioError(path, option, f"cannot write into {existing} (permission denied)")
    if create:
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ScenarioError(path, option, f"cannot create folder ({exc.strerror or exc})") from None
    return path


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: temp file in the same folder, fsync, rename.

    The folder is created if missing.  If the write fails or is interrupted, ``path`` keeps its
    old content and no temp file is left behind.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "out.bin"
    >>> atomic_write_bytes(target, b"abc")
    >>> target.read_bytes()
    b'abc'
    """
    with replacing(path) as tmp, open(tmp, "xb") as fh:  # "x": a fresh file, ordinary permissions
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    r"""Write ``text`` (UTF-8) to ``path`` atomically, like :func:`atomic_write_bytes`.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "sub" / "note.txt"
    >>> atomic_write_text(target, "héllo\n")
    >>> target.read_text(encoding="utf-8")
    'héllo\n'
    """
    atomic_write_bytes(path, text.encode("utf-8"))


def jsonable(value: Any) -> Any:
    """``value`` made of JSON types only; a non-finite float becomes None (``null``).

    Dicts (keys as strings), lists and tuples are converted recursively; numpy scalars and
    arrays become Python numbers and lists; an object JSON cannot represent becomes its ``str``.

    Examples
    --------
    >>> jsonable({"a": float("inf"), "b": (1, 2.5, float("nan")), "c": None})
    {'a': None, 'b': [1, 2.5, None], 'c': None}
    """
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if hasattr(value, "tolist") and type(value).__module__ == "numpy":  # numpy scalar or array
        return jsonable(value.tolist())
    return str(value)


def dumps_json(value: Any, **kwargs: Any) -> str:
    """``json.dumps`` of :func:`jsonable` ``(value)``: always valid JSON (keyword arguments passed on).

    Examples
    --------
    >>> dumps_json({"ratio": float("inf"), "n": 3})
    '{"ratio": null, "n": 3}'
    """
    return json.dumps(jsonable(value), allow_nan=False, **kwargs)


__all__ = ["replacing", "atomic_write_bytes", "atomic_write_text", "jsonable", "dumps_json"]

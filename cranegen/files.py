"""Files: atomic result writes, output-folder checks, strict JSON, and reading the user's TOML.

Every result file cranegen writes goes through :func:`write_atomic`: the
bytes land in a temporary file in the same folder, which is then renamed over
the target, so a crash or Ctrl-C leaves either the old file or the new one,
never half of one.  :func:`writable_dir` proves an output folder usable
*before* a long computation starts.  :func:`to_json` writes strict JSON
(RFC 8259 has no NaN or Infinity: non-finite numbers become ``null``).

This module imports nothing of cranegen but :mod:`cranegen.errors`: every
layer may use it.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import tomllib
from collections.abc import Callable
from pathlib import Path

from .errors import UserError


def write_atomic(path: str | Path, content: str | bytes | Callable[[str], None]) -> Path:
    """Write ``content`` to ``path`` through a temporary file and a rename.

    Parameters
    ----------
    path : target file; its folder must exist
    content : text (written as UTF-8 with ``\\n`` line ends), bytes, or a
        callable that writes the file whose name it is given (for writers
        such as ``numpy.savetxt``)

    Returns
    -------
    Path
        ``path``, now holding the complete new content (mode 0644).
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        if callable(content):
            os.close(fd)
            content(tmp)
        else:
            with os.fdopen(fd, "wb") as fh:
                fh.write(content.encode() if isinstance(content, str) else content)
        os.chmod(tmp, 0o644)  # mkstemp creates 0600
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def writable_dir(path: str | Path, option: str) -> Path:
    """Create the output folder ``path`` now and prove it is writable.

    Checked before the computation, so a run of minutes cannot fail at its
    end, and a numerical failure can always keep its partial results.
    ``option`` names the input in the message (an option, or "output folder").
    """
    path = Path(path)
    for parent in [path, *path.parents]:
        if parent.exists():
            if not parent.is_dir():
                what = "is a file" if parent == path else f"is inside {str(parent)!r}, which is a file"
                raise UserError(f"{option} {str(path)!r} {what}, not a folder (allowed: a folder that exists "
                                f"or can be created)")
            break
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=path, prefix=".cranegen-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise UserError(f"{option} {str(path)!r}: cannot write to this folder ({err.strerror or err}); "
                        f"choose a folder you can write to") from None
    return path


def json_ready(obj):
    """``obj`` with numpy values made plain, paths made strings and non-finite floats made ``None``."""
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if hasattr(obj, "tolist"):  # numpy arrays and scalars
        return json_ready(obj.tolist())
    if hasattr(obj, "value") and hasattr(type(obj), "__members__"):  # an Enum: its value
        return json_ready(obj.value)
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def csv_text(rows: list[dict], columns) -> str:
    """``rows`` (dicts) as CSV text with the header ``columns``: floats to 6 significant digits, a
    non-finite float as an empty field, anything else as ``str``."""
    def field(x) -> str:
        if isinstance(x, float):
            return f"{x:.6g}" if math.isfinite(x) else ""
        return str(x)

    return ",".join(columns) + "\n" + "".join(",".join(field(r[c]) for c in columns) + "\n" for r in rows)


def to_json(obj, indent: int | None = 2) -> str:
    """Strict JSON text of ``obj`` (see :func:`json_ready`); never contains NaN or Infinity."""
    return json.dumps(json_ready(obj), indent=indent, allow_nan=False)


def write_json(path: str | Path, obj, indent: int | None = 2) -> Path:
    """Write ``obj`` as strict JSON to ``path``, atomically."""
    return write_atomic(path, to_json(obj, indent) + "\n")


def read_toml(path: str | Path, kind: str) -> dict:
    """The TOML file ``path`` as a dict; a UserError names the file and what is wrong with it.

    ``kind`` says what the file is in the message ("scenario file", "sweep file"):
    missing, unreadable, not UTF-8 text, or not TOML (with line and column).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError(f"{kind} {str(path)!r} does not exist") from None
    except UnicodeDecodeError as err:
        # not an OSError: it has no strerror
        raise UserError(f"{kind} {str(path)!r} is not a UTF-8 text file ({err.reason} at byte {err.start}); "
                        f"a {kind} is TOML text") from None
    except OSError as err:
        raise UserError(f"{kind} {str(path)!r} cannot be read: {err.strerror or err}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise UserError(f"{kind} {str(path)!r} is not valid TOML: {err}") from None

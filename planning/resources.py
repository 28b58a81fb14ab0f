"""Where the bundled data files are: the object catalogue, robot profiles and the demo scene.

They live in the repository's top-level ``scenes/`` folder (the agreed layout, see
docs/architecture.md "Layout" and "Packaging"). ``pyproject.toml`` maps that folder onto the
package ``dbrp_scenes``, so a wheel carries the same files and :mod:`importlib.resources` finds
them wherever the wheel is installed. Run straight from a source checkout (no install, or another
checkout installed in editable mode), the checkout's own ``scenes/`` folder is used, so that a
working tree always reads its own files.
"""

from __future__ import annotations

import atexit
import contextlib
from importlib import resources
from pathlib import Path

PACKAGE = "dbrp_scenes"
_ROOT = Path(__file__).resolve().parents[1]
_CHECKOUT_SCENES = _ROOT / "scenes"
_extracted = contextlib.ExitStack()  # files unpacked from a zipped install live until exit
atexit.register(_extracted.close)


def running_from_checkout() -> bool:
    """True when ``planning`` is imported from a source checkout (``pyproject.toml`` beside it)."""
    return (_ROOT / "pyproject.toml").is_file() and (_CHECKOUT_SCENES / "__init__.py").is_file()


def bundled_file(*parts: str) -> Path:
    """The path of a bundled data file, e.g. ``bundled_file("robots", "delta.toml")``.

    Always a real file on disk (the loaders cache by path and the session stores it). Raises
    ``FileNotFoundError`` naming the file when neither the checkout nor the installed package
    has it.
    """
    if running_from_checkout():
        path = _CHECKOUT_SCENES.joinpath(*parts)
    else:
        try:
            res = resources.files(PACKAGE).joinpath(*parts)
        except ModuleNotFoundError:
            raise FileNotFoundError(
                f"bundled data {'/'.join(parts)}: package {PACKAGE!r} is not installed "
                "(reinstall dbrp, or pass the file explicitly)"
            ) from None
        if isinstance(res, Path):
            path = res
        elif res.is_file():
            path = _extracted.enter_context(resources.as_file(res))
        else:
            path = Path(str(res))
    if not path.is_file():
        raise FileNotFoundError(f"bundled data file missing: {path}")
    return path

"""Content digests: of one file, of a set of files, of the package's sources.

One way to hash, used by the stamps of :mod:`fql.pipeline.reproduce`, the keys of stored models
(:mod:`fql.storage.store`) and the report's source digest. Every digest covers the files' paths
relative to a root as well as their bytes, so a moved module changes it too.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path

from fql.storage.paths import ROOT

PACKAGE = Path(__file__).resolve().parents[1]  # the fql package, in a checkout or installed


def sha256_file(path: Path) -> str:
    """sha256 (hex) of the bytes of ``path``."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def files_digest(files: Sequence[Path], root: Path = ROOT) -> str:
    """sha256 over the files' paths (relative to ``root``) and contents, in sorted order."""
    h = hashlib.sha256()
    for f in sorted(Path(p) for p in files):
        h.update(f.relative_to(root).as_posix().encode() + b"\0")
        h.update(sha256_file(f).encode() + b"\n")
    return h.hexdigest()


def package_sources(package: Path = PACKAGE) -> list[Path]:
    """Every ``.py`` file of the package, its subpackages included."""
    return sorted(p for p in Path(package).rglob("*.py") if "__pycache__" not in p.parts)


def package_digest(package: Path = PACKAGE) -> str:
    """:func:`files_digest` of :func:`package_sources`, paths relative to the package's parent."""
    return files_digest(package_sources(package), Path(package).parent)

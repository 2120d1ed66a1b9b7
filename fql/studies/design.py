"""Two-level factorial designs and their effect models, for the search over the readings of
the paper (notebook ``13_which_reading``, docs/model.md §7.24).

Factors are letters; a run is a row of ±1 (-1: the first level, the preset's reading). A
regular fraction (:func:`fraction`) is a full factorial in the base letters with each generated
letter the product of its generator word's columns; its defining relation
(:func:`defining_words`) holds every word that is +1 on every run, and its resolution
(:func:`resolution`) is the length of the shortest word: in a design of resolution ``R`` no
effect of order ``a`` is aliased with an effect of order below ``R - a``, so every term of
order up to ``m`` is estimable clear of every other such term when ``R > 2 m``
(:func:`clear_order`). The effect model (:func:`fit_effects`) takes the orthogonal contrasts
of those terms and predicts any of the ``2**k`` combinations (:func:`predict`), run or not.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping

import numpy as np

from fql.model import checks


def _gens(generators: Mapping[str, str]) -> dict[str, str]:
    out = dict(generators)
    for g, w in out.items():
        if len(g) != 1 or not w or g in w or len(set(w)) != len(w):
            checks.fail("generators", dict(generators), "one letter -> a word of other, distinct "
                        "letters each (e.g. {'M': 'ABC'})")
    return out


def fraction(letters: str, generators: Mapping[str, str]) -> np.ndarray:
    """The regular fraction on ``letters`` (columns in that order): a full factorial in the
    letters that are not generated (run ``r`` has the ``j``-th base letter at +1 exactly when bit
    ``j`` of ``r`` is set; run 0 is every base letter at -1), each generated letter the product of
    its word's columns. ``(2**base, len(letters))`` of ±1, int64."""
    gens = _gens(generators)
    if len(set(letters)) != len(letters) or not set(gens) <= set(letters) or not all(
            set(w) <= set(letters) - set(gens) for w in gens.values()):
        checks.fail("letters", letters, "distinct letters holding every generator and its word "
                    "(words of base letters only)")
    base = [c for c in letters if c not in gens]
    runs = np.arange(2 ** len(base))
    cols = {b: np.where((runs >> j) & 1, 1, -1) for j, b in enumerate(base)}
    for g, w in gens.items():
        cols[g] = np.prod([cols[b] for b in w], axis=0)
    return np.column_stack([cols[c] for c in letters]).astype(np.int64)


def full_factorial(k: int) -> np.ndarray:
    """Every combination of ``k`` two-level factors, ``(2**k, k)`` of ±1 (:func:`fraction` with
    no generator)."""
    k = checks.integer(k, "k", 1, 24, "2**k runs")
    return fraction("".join(chr(ord("a") + i) for i in range(k)), {})


def defining_words(generators: Mapping[str, str]) -> list[str]:
    """Every word of the defining relation (``2**g - 1`` products of the generator words
    ``letter + word``), as sorted letter strings, shortest first."""
    words = [set(w) | {g} for g, w in _gens(generators).items()]
    out = []
    for r in range(1, len(words) + 1):
        for combo in itertools.combinations(words, r):
            sym: set[str] = set()
            for w in combo:
                sym ^= w
            out.append("".join(sorted(sym)))
    return sorted(out, key=lambda w: (len(w), w))


def resolution(generators: Mapping[str, str], k: int | None = None) -> int:
    """The resolution: the length of the shortest word of the defining relation (a full
    factorial, with no word, has none: then ``k + 1`` if ``k`` is given, else a large number)."""
    words = defining_words(generators)
    if not words:
        return (k + 1) if k is not None else 10**6
    return min(len(w) for w in words)


def clear_order(generators: Mapping[str, str], k: int) -> int:
    """The highest order ``m`` such that every term of order up to ``m`` is estimable clear of
    every other such term (``resolution > 2 m``), at most ``k``."""
    return min(k, (resolution(generators, k) - 1) // 2)


def roman(n: int) -> str:
    """``n`` (1-39) in Roman numerals, as resolutions are written (``6`` -> ``"VI"``)."""
    n = checks.integer(n, "n", 1, 39)
    out = ""
    for value, sym in ((10, "X"), (9, "IX"), (5, "V"), (4, "IV"), (1, "I")):
        while n >= value:
            out, n = out + sym, n - value
    return out


def terms(letters: str, order: int = 2) -> list[str]:
    """Every term of order 1 to ``order``: ``"A"``, ..., ``"AB"``, ..., by order, then letter."""
    order = checks.integer(order, "order", 1, len(letters))
    return ["".join(c) for r in range(1, order + 1) for c in itertools.combinations(letters, r)]


def term_column(x: np.ndarray, term: str, letters: str) -> np.ndarray:
    """The ±1 contrast column of ``term``: the product of its letters' columns of ``x``."""
    return np.prod([np.asarray(x)[:, letters.index(c)] for c in term], axis=0)


def fit_effects(x: np.ndarray, y: np.ndarray, letters: str, order: int) -> dict[str, float]:
    """The coefficients of the model ``y = b0 + sum_t b_t c_t`` over the terms up to ``order``
    (``c_t`` the ±1 contrast of term ``t``), for a design ``x`` in which those contrasts are
    orthogonal (checked: ``ValueError`` otherwise, naming an aliased pair): ``b_t = mean(y
    c_t)``, key ``""`` for ``b0``. (A main effect as "second level minus first" is ``2 b_t``.)"""
    x = np.asarray(x)
    y = np.asarray(y, dtype=float)
    if x.ndim != 2 or x.shape != (len(y), len(letters)):
        checks.fail("x", checks.shaped(x), f"one row per response ({len(y)}) and one column per "
                    f"letter ({len(letters)})")
    names = ["", *terms(letters, order)]
    cols = np.column_stack([np.ones(len(y))] + [term_column(x, t, letters) for t in names[1:]])
    gram = cols.T @ cols
    if not np.array_equal(gram, len(y) * np.eye(len(names))):
        i, j = np.argwhere(np.triu(gram != len(y) * np.eye(len(names)), 1))[0]
        checks.fail("order", order, f"an order whose terms the design keeps apart ({names[i] or '1'} "
                    f"and {names[j]} are aliased)")
    coef = cols.T @ y / len(y)
    return dict(zip(names, map(float, coef), strict=True))


def predict(coef: Mapping[str, float], x: np.ndarray, letters: str) -> np.ndarray:
    """The effect model ``coef`` (:func:`fit_effects`) at the runs ``x`` (±1 rows)."""
    x = np.asarray(x)
    out = np.full(len(x), float(coef.get("", 0.0)))
    for t, b in coef.items():
        if t:
            out += b * term_column(x, t, letters)
    return out


__all__ = ["clear_order", "defining_words", "fit_effects", "fraction", "full_factorial", "predict",
           "resolution", "roman", "term_column", "terms"]

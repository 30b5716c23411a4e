"""'Did you mean': the nearest of the names a call, a scenario file or the command line takes, for a
misspelled one (difflib's ratio; no NumPy, so that the command line can use it before the heavy imports)."""

from __future__ import annotations

import difflib

CUTOFF = 0.6
"""The least similarity (difflib's ratio, 0 to 1) of a name suggested."""


def did_you_mean(word, candidates) -> str:
    """``"; did you mean NAME?"`` for the candidate nearest ``word``, or ``""`` where none is near.

    Parameters
    ----------
    word : str
        The name given (anything else suggests nothing).
    candidates : iterable of str
        The names that would have been taken (``word`` itself among them is left out).
    """
    if not isinstance(word, str) or not word:
        return ""
    names = sorted({c for c in candidates if isinstance(c, str) and c != word})
    match = difflib.get_close_matches(word, names, n=1, cutoff=CUTOFF)
    return f"; did you mean {match[0]}?" if match else ""

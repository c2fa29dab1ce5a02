"""A generation's kept Evaluations as rows (cdr.ROW), for the bag: a batch of answers is one append.

The coordinator keeps an answer as an individual's evaluation as it comes, and
may keep another later (a check replaced it). Rather than write each into a row
of its own, it appends the rows it keeps, a worker's batch at a time, and the
last one kept of each individual is its evaluation (`last`).
"""

from __future__ import annotations

import numpy as np

from npc_ga.nodes import cdr


class KeptRows:
    """The rows kept for the `count` individuals of one generation, in the order kept."""

    def __init__(self, count: int):
        self.count = count
        self.texts: list = []  # (run id, worker, end reason), which the rows of `last` index
        self._codes: dict = {}
        self._parts: list = []  # (rows, the index in `texts` of each of their own texts)

    def add_batch(self, rows: np.ndarray, texts: list) -> None:
        """Append `rows`, whose `text` indexes `texts` (a batch's columns, cdr.EvaluationColumns)."""
        self._parts.append((rows, np.array([self._code(text) for text in texts], dtype=np.uint32)))

    def add(self, msg) -> None:
        """Append the row of one Evaluation (a message, or EvaluationFields)."""
        row = np.zeros(1, cdr.ROW)
        for name in cdr.ROW_NUMBERS:
            row[name] = getattr(msg, name)
        self._parts.append((row, np.array([self._code((msg.run_id, msg.worker, msg.end_reason))], dtype=np.uint32)))

    def last(self) -> np.ndarray:
        """Return the last row kept of each individual, by individual, its `text` indexing `texts`.

        Raises:
            ValueError: an individual has none (its evaluation was never kept).
        """
        if not self._parts:
            if self.count:
                raise ValueError(f"no row kept of the {self.count} individuals")
            return np.zeros(0, cdr.ROW)
        rows = np.concatenate([rows for rows, _ in self._parts])
        rows["text"] = np.concatenate([codes[part["text"]] for part, codes in self._parts])
        where = np.full(self.count, -1, dtype=np.int64)
        np.maximum.at(where, rows["individual"].astype(np.int64), np.arange(len(rows)))
        missing = np.flatnonzero(where < 0)
        if missing.size:
            raise ValueError(f"no row kept of individual {int(missing[0])} (and {missing.size - 1} more)")
        return rows[where]

    def _code(self, text: tuple) -> int:
        code = self._codes.get(text)
        if code is None:
            code = self._codes[text] = len(self.texts)
            self.texts.append(text)
        return code

"""A run directory's status, its log's content included: the one
classification ``research.aggregate`` and ``research.summary`` share.

``research.episode.completeness.check_files`` decides from the files and the
fingerprint metrics.json records (sizes and SHA-256: no log is decoded).
What a fingerprint cannot vouch for by itself is that the log it hashes
says what metrics.json says: the run checks that once, as it finishes
(``verify_log``, before it writes metrics.json), so an intact fingerprint
means an agreeing log. A run without a fingerprint (written before it
existed) has its log's result decoded here instead (``read_result``, which
reads the run's result and not its frames, as ``load_run`` would).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from research.episode.completeness import COMPLETE, INCOMPLETE, RunStatus, check_files
from research.log.reader import LogError, read_result

# what the log's run/result must share with metrics.json
AGREE = ("steps", "outcome", "planner", "scenario", "seed")


def disagreement(result: dict, metrics: dict) -> list[str]:
    """The AGREE keys on which a log's result and metrics.json differ."""
    return [f"{k}: log {result.get(k)!r}, metrics.json {metrics.get(k)!r}" for k in AGREE
            if k in metrics and result.get(k) != metrics.get(k)]


def verify_log(path: Path, metrics: dict) -> None:
    """Read the just-written log back; LogError unless it is complete and its
    result agrees with ``metrics`` (a disk that filled while the log was
    written leaves a short file that the writer did not notice)."""
    result = read_result(path)
    wrong = disagreement(result, metrics)
    if wrong:
        raise LogError(path, f"the log disagrees with metrics.json ({'; '.join(wrong)})")


def classify(run_dir: Path, log_name: str = "episode.rrd", planned: dict | None = None,
             decode: bool = False) -> RunStatus:
    """``check_files``, then, for a run that is complete by its files but has
    no fingerprint (or ``decode``), its log's result against metrics.json."""
    status = check_files(run_dir, log_name, planned)
    if status.status != COMPLETE or not (decode or status.needs_decoding):
        return status
    log = Path(run_dir) / log_name
    if not log.is_file():  # a run without a log (log.enabled=false): nothing to decode
        return status
    try:
        verify_log(log, status.metrics or {})
    except LogError as err:
        return dataclasses.replace(status, status=INCOMPLETE, reason=f"{log_name}: {err.reason}")
    return dataclasses.replace(status, needs_decoding=False)

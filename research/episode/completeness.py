"""Is a run directory a finished run? The one definition of "complete".

A run is **complete** when every one of these holds, checked in this order
(the first that fails is the reason given):

1. ``metrics.json`` is readable JSON holding every key of
   ``research.episode.metrics.REQUIRED_KEYS`` (a run written before the
   standard metrics of ``LATER_KEYS`` existed lacks those, and is complete:
   the tables show them as missing) and the run's fingerprint
   (``FINGERPRINT_KEYS``), and its values hash to its ``metrics_sha256``.
   The run writes it last and atomically: its existence marks the run's end.
2. ``config.yaml`` is readable and its SHA-256 is the ``config_sha256``
   metrics.json recorded.
3. The log: when the run recorded one (``log_sha256`` not null), the file is
   there and its size and SHA-256 are ``log_bytes`` and ``log_sha256``. A
   truncated, bit-flipped or mixed log fails here without being decoded.
   (The run read the log back before it recorded the fingerprint:
   research.log.status.verify_log, so a fingerprint vouches for content
   whose steps and outcome equal metrics.json's.)
4. The job's identity: ``job.json`` (research.episode.rundir, written as the
   run claimed its directory) names the same config (``config_sha256``), and
   every plain ``key=value`` override it recorded has that value in
   config.yaml; when a sweep's plan is given, the job's number and overrides
   are the plan's.

Otherwise the directory is **incomplete** (with the reason), or **failed**
when the job ended with an error that was recorded (the sweep's progress
markers, research.sweep.progress). A planned job with no directory and no
record of starting is **never started**. Runs written before the
fingerprint existed have none: research.log.status decodes their log
instead (steps and outcome against metrics.json).

This module reads files only; decoding a log is research.log's.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from research.episode.metrics import REQUIRED_KEYS
from research.episode.rundir import read_job

COMPLETE, INCOMPLETE, FAILED, NEVER_STARTED = "complete", "incomplete", "failed", "never started"
STATUSES = (COMPLETE, INCOMPLETE, FAILED, NEVER_STARTED)
FINGERPRINT_KEYS = ("log_bytes", "log_sha256", "config_sha256", "metrics_sha256")
METRICS, CONFIG = "metrics.json", "config.yaml"


@dataclass(frozen=True)
class RunStatus:
    """One run directory's (or planned job's) status. ``metrics``: the
    metrics.json contents when readable; ``job``: job.json's; ``num`` and
    ``overrides``: the job's, from the plan or job.json, when known."""

    path: Path | None
    status: str
    reason: str = ""
    metrics: dict | None = None
    job: dict | None = None
    num: int | None = None
    overrides: tuple[str, ...] = ()
    needs_decoding: bool = False  # complete so far, but no fingerprint vouches for the log's content


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def metrics_digest(metrics: dict) -> str:
    """SHA-256 of the metrics without the fingerprint, keys sorted: an edited
    or mixed metrics.json no longer matches its own ``metrics_sha256``."""
    plain = {k: v for k, v in metrics.items() if k not in FINGERPRINT_KEYS}
    return hashlib.sha256(json.dumps(plain, sort_keys=True).encode()).hexdigest()


def text_sha256(text: str) -> str:
    """SHA-256 of a text as the run writes it (UTF-8): config.yaml's in
    job.json and metrics.json."""
    return hashlib.sha256(text.encode()).hexdigest()


def fingerprint(log: Path | None, config_yaml: str, metrics: dict) -> dict:
    """The FINGERPRINT_KEYS of a finished run: the log's size [bytes] and
    SHA-256 (None without a log), the config text's and the metrics' SHA-256."""
    return {
        "log_bytes": None if log is None else log.stat().st_size,
        "log_sha256": None if log is None else sha256_of(log),
        "config_sha256": text_sha256(config_yaml),
        "metrics_sha256": metrics_digest(metrics),
    }


def _plain_overrides_disagree(config_text: str, overrides) -> list[str]:
    """The ``key=value`` overrides whose key holds a plain value in the
    config that differs from the one given (group choices such as
    ``planner=iapf``, ``hydra.*`` and deletions are the config hash's)."""
    import yaml

    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    try:
        config = yaml.load(config_text, Loader=loader) or {}
    except yaml.YAMLError:
        return ["config.yaml is not YAML"]
    wrong = []
    for line in overrides or ():
        key, sep, value = str(line).lstrip("+").partition("=")
        if not sep or key.startswith(("hydra.", "~")) or key == "hydra":
            continue
        node, found = config, True
        for part in key.split("."):
            if isinstance(node, dict) and part in node:
                node = node[part]
            else:
                found = False
                break
        if not found or isinstance(node, (dict, list)):
            continue
        try:
            given = yaml.load(value, Loader=loader)
        except yaml.YAMLError:
            given = value
        if given != node and str(given) != str(node):
            wrong.append(f"{key}={value} (config.yaml has {node!r})")
    return wrong


def check_files(run_dir: Path, log_name: str = "episode.rrd", planned: dict | None = None) -> RunStatus:
    """The status of ``run_dir`` from its files alone (see the module
    docstring); ``planned``: the plan's entry of this job (``num``,
    ``overrides``), when the sweep has a plan."""
    run_dir = Path(run_dir)
    job = read_job(run_dir)
    num = planned.get("num") if planned else (job or {}).get("num")
    overrides = tuple((planned or job or {}).get("overrides") or ())

    def status(state: str, reason: str = "", metrics: dict | None = None, needs_decoding: bool = False) -> RunStatus:
        return RunStatus(run_dir, state, reason, metrics, job, num, overrides, needs_decoding)

    path = run_dir / METRICS
    if not path.is_file():
        if (run_dir / f"{log_name}.partial").exists():
            return status(INCOMPLETE, f"no {METRICS}: the episode was interrupted (only {log_name}.partial)")
        if (run_dir / log_name).exists():
            return status(INCOMPLETE, f"no {METRICS} beside a finished {log_name}: the run stopped after its log "
                                      "(a full disk, a kill)")
        return status(INCOMPLETE, f"no {METRICS}: the job stopped before its end, or is still running")
    try:
        metrics = json.loads(path.read_text())
        if not isinstance(metrics, dict):
            raise ValueError("not a JSON object")
    except (OSError, ValueError) as err:
        return status(INCOMPLETE, f"unreadable {METRICS}: {err}")
    missing = [k for k in REQUIRED_KEYS if k not in metrics]
    if missing:
        return status(INCOMPLETE, f"{METRICS} lacks {', '.join(missing)} (written by an older version?)", metrics)
    try:
        config_text = (run_dir / CONFIG).read_text()
    except (OSError, UnicodeDecodeError) as err:
        return status(INCOMPLETE, f"unreadable {CONFIG}: {getattr(err, 'strerror', None) or err}", metrics)
    config_sha = hashlib.sha256(config_text.encode()).hexdigest()
    has_fingerprint = all(k in metrics for k in FINGERPRINT_KEYS)
    log = run_dir / log_name
    if has_fingerprint:
        if metrics_digest(metrics) != metrics["metrics_sha256"]:
            return status(INCOMPLETE, f"{METRICS} was changed after the run wrote it (its values no longer match "
                                      "its metrics_sha256)", metrics)
        if config_sha != metrics["config_sha256"]:
            return status(INCOMPLETE, f"{CONFIG} is not the one {METRICS} was written with (its SHA-256 differs)",
                          metrics)
        if metrics["log_sha256"] is not None:
            if not log.is_file():
                return status(INCOMPLETE, f"{log_name} is missing ({METRICS} records one)", metrics)
            size = log.stat().st_size
            if size != metrics["log_bytes"]:
                return status(INCOMPLETE, f"{log_name} has {size} bytes, {METRICS} records {metrics['log_bytes']} "
                                          "(truncated or rewritten)", metrics)
            if sha256_of(log) != metrics["log_sha256"]:
                return status(INCOMPLETE, f"{log_name}'s SHA-256 is not the one {METRICS} records "
                                          "(corrupted or rewritten)", metrics)
    elif not log.is_file():
        return status(INCOMPLETE, f"no {log_name} and no fingerprint in {METRICS} to tell whether it had one",
                      metrics)
    if job is not None:
        if job.get("config_sha256") not in (None, config_sha):
            return status(INCOMPLETE, f"{CONFIG} is not the config of the job that claimed the directory "
                                      f"(job #{job.get('num')}: {' '.join(job.get('overrides') or [])})", metrics)
        wrong = _plain_overrides_disagree(config_text, job.get("overrides"))
        if wrong:
            return status(INCOMPLETE, f"{CONFIG} does not match its job's overrides: {'; '.join(wrong)}", metrics)
    if planned is not None:
        if job is None:
            return status(INCOMPLETE, "no job.json: nothing says which planned job this directory holds", metrics)
        if list(job.get("overrides") or []) != list(planned.get("overrides") or []) or job.get("num") != planned.get(
                "num"):
            return status(INCOMPLETE, f"the directory holds job #{job.get('num')} "
                                      f"({' '.join(job.get('overrides') or [])}), not the plan's", metrics)
        wrong = _plain_overrides_disagree(config_text, planned.get("overrides"))
        if wrong:
            return status(INCOMPLETE, f"{CONFIG} does not match the planned job: {'; '.join(wrong)}", metrics)
    return status(COMPLETE, "", metrics, needs_decoding=not has_fingerprint)

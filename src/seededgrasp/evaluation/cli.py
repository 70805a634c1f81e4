"""``seededgrasp eval``, ``eval-language``, ``eval-retest`` and ``eval-offsets``: thin wrappers that print reports."""

from __future__ import annotations

import json
import sys

from seededgrasp.errors import SeededGraspError
from seededgrasp.evaluation.config import EvalConfig, LanguageConfig
from seededgrasp.evaluation.offsets import OffsetsConfig
from seededgrasp.evaluation.retest import RetestConfig


def main_eval(cfg: EvalConfig) -> None:
    """Success rates of a grasp policy in simulation (lift test), per gripper, with 95% CIs."""
    from seededgrasp.evaluation.report import REPORT_MD, markdown
    from seededgrasp.evaluation.runner import evaluate

    summary = evaluate(cfg, progress=not cfg.json)
    if cfg.json:
        print(json.dumps({k: v for k, v in summary.items() if k != "per_object"}, indent=2))
    else:
        print(markdown(summary).split("\n## Protocol")[0].rstrip())
        print(f"\nreport: {cfg.out / REPORT_MD} (and report.json, report.png)")
    check_errors(summary, cfg.out / REPORT_MD)


def check_errors(summary: dict, report) -> None:
    """Say on stderr which jobs failed (their records say why; a rerun retries them), and
    exit non-zero when every job did: a table of zero trials is not a result."""
    errors = summary.get("errors") or []
    if not errors:
        return
    first = errors[0]
    print(
        f"{len(errors)} job(s) failed and were skipped (rerun to retry; all in {report}): "
        f"{first['gripper']} {first['scene']}: {first['error']}",
        file=sys.stderr,
    )
    if len(errors) >= summary["jobs"]["planned"]:
        raise SeededGraspError(
            f"every job failed, so there is no result; first: {first['gripper']} "
            f"{first['scene']}: {first['error']}"
        )


def main_language(cfg: LanguageConfig) -> None:
    """Language test: object recognition and grasp success per prompt kind (easy/difficult)."""
    from seededgrasp.evaluation.language import LANGUAGE_MD, evaluate_language, language_markdown

    summary = evaluate_language(cfg, progress=not cfg.json)
    if cfg.json:
        print(json.dumps({k: summary[k] for k in ("easy", "difficult", "overall")}, indent=2))
    else:
        print(language_markdown(summary).rstrip())
        print(f"\nreport: {cfg.out / LANGUAGE_MD} (and language.json)")


def main_retest(cfg: RetestConfig) -> None:
    """How repeatable the lift test is: every sample of an every-sample eval folder tested
    again, as is and with its palm moved (resumable); what that leaves for a ranker."""
    from seededgrasp.evaluation.retest import SUMMARY, markdown, retest

    summary = retest(cfg, progress=not cfg.json)
    if cfg.json:
        print(json.dumps(summary, indent=2))
    else:
        print(markdown(summary))
        print(f"\nsummary: {cfg.out / SUMMARY}")


def main_offsets(cfg: OffsetsConfig) -> None:
    """Is the generator's pose biased? Every trial's grasp of an eval folder tested again,
    moved along and turned about its approach axis (resumable)."""
    from seededgrasp.evaluation.offsets import SUMMARY, markdown, offsets

    summary = offsets(cfg, progress=not cfg.json)
    if cfg.json:
        print(json.dumps(summary, indent=2))
    else:
        print(markdown(summary))
        print(f"\nsummary: {cfg.out / SUMMARY}")

"""Studies built on the library: the comparison with baselines, the report of a config, claims
as data, and the figures and documents they write."""

from ._claims import CLAIM_METRICS, COMPARISONS, Claim, evaluate_claims
from ._compare import (
    COMPARE_FILES,
    CONTROLLERS,
    CompareOptions,
    build_controllers,
    run_comparison,
)
from ._document import Document
from ._guarantee import certified_sets, smc_set
from ._report import REPORT_FILES, PaperSpec, ReportOptions, build_report, run_report

__all__ = ["run_comparison", "build_controllers", "CompareOptions", "CONTROLLERS", "run_report",
           "build_report", "PaperSpec", "Claim", "evaluate_claims", "CLAIM_METRICS",
           "COMPARISONS", "Document", "REPORT_FILES", "COMPARE_FILES", "ReportOptions",
           "certified_sets", "smc_set"]

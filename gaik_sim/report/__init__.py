"""The energy report: the paper's per-degree energy model (eq. 4) against torque-based physics.

The studies compute the numbers (`studies`): `stats` (rank statistics), `balance` (potential energy,
static torques, the per-segment energy breakdown), `ranking` (candidate cycles, solution files), `timing`
(the time section: eq. (5), ruckig and torque-limited time, the time ranking study), `uncertainty` (the
bands over parameter sets), `bounds` (the committed bounds). Rendering shows them (`render`): `verdict`
(the sentences), `figures` (matplotlib, Agg backend), `page` (blocks rendered to HTML and Markdown),
`uncertainty` (the bands' words and page section), `fmt` (number formats). `document` (`build_report`:
report.json, the page, the figures) joins the two, and `inputs` reads a run folder or a checkpoint
back. The document (`report.json`) holds every number the page shows, so the page is a
deterministic function of it: same inputs and seed -> byte-identical files.
"""

from .document import FIGURE_FILES, REPORT_FORMAT, build_report, cycle_figures
from .inputs import (
    RUN_RECORDING,
    RUN_SUMMARY,
    RunInput,
    checkpoint_beside,
    load_population,
    load_run,
)
from .render.figures import (
    FIGURE_DPI,
    plot_candidates,
    plot_durations,
    plot_energy,
    plot_energy_cells,
    plot_solutions,
    plot_time_series,
)
from .render.page import Block, render_html, render_markdown
from .render.sections import page_blocks
from .render.verdict import (
    MAX_INTERVAL_WIDTH,
    POSITIONING_SLACK_M,
    TRACKING_SLACK_RAD,
    energy_overview,
    explain_segment,
    verdict,
)
from .studies.balance import (
    REST_SHARE,
    energy_breakdown,
    potential_energy_J,
    segment_integral,
    static_torque_Nm,
    widest_gap,
)
from .studies.ranking import (
    NEAR_GROUP,
    NEAR_SPREAD_RAD,
    POPULATION_GROUP,
    RANDOM_GROUP,
    candidate_groups,
    candidate_study,
    energy_model_of,
    random_feasible_cycles,
    solution_files,
    study_statistics,
)
from .studies.stats import discordant_pair_fraction, rank_agreement, spearman_interval, spearman_rho
from .studies.timing import FASTEST_SLACK, cycle_times, time_study, time_verdict
from .studies.uncertainty import (
    CONCLUSIONS,
    FIGURES,
    ROBUST_SHARE,
    chance_rho,
    influential,
    sensitivity,
    uncertainty_study,
)

__all__ = [
    "spearman_rho",
    "discordant_pair_fraction",
    "spearman_interval",
    "rank_agreement",
    "potential_energy_J",
    "static_torque_Nm",
    "segment_integral",
    "energy_breakdown",
    "widest_gap",
    "REST_SHARE",
    "random_feasible_cycles",
    "candidate_groups",
    "candidate_study",
    "study_statistics",
    "solution_files",
    "energy_model_of",
    "cycle_times",
    "time_study",
    "time_verdict",
    "FASTEST_SLACK",
    "NEAR_SPREAD_RAD",
    "RANDOM_GROUP",
    "NEAR_GROUP",
    "POPULATION_GROUP",
    "explain_segment",
    "energy_overview",
    "verdict",
    "MAX_INTERVAL_WIDTH",
    "TRACKING_SLACK_RAD",
    "POSITIONING_SLACK_M",
    "FIGURE_DPI",
    "plot_energy",
    "plot_energy_cells",
    "plot_time_series",
    "plot_durations",
    "plot_candidates",
    "plot_solutions",
    "Block",
    "render_html",
    "render_markdown",
    "page_blocks",
    "REPORT_FORMAT",
    "FIGURE_FILES",
    "cycle_figures",
    "build_report",
    "FIGURES",
    "CONCLUSIONS",
    "ROBUST_SHARE",
    "uncertainty_study",
    "sensitivity",
    "influential",
    "chance_rho",
    "RUN_SUMMARY",
    "RUN_RECORDING",
    "RunInput",
    "load_run",
    "load_population",
    "checkpoint_beside",
]

"""Robustness campaigns: a grid of factors times Monte Carlo draws of an uncertain vehicle,
run on all cores or a Ray cluster, one Parquet row per run (docs/campaigns.md).

    from armftc.campaign import load_spec, run_campaign, summarize, summary_markdown
    spec = load_spec("scenarios/campaigns/paper_uncertain.toml")
    result = run_campaign(spec, "paper_uncertain")          # resumable
    print(summary_markdown(summarize(result.table())))

Modules: :mod:`~armftc.campaign.spec` (what runs), :mod:`~armftc.campaign.uncertainty`
(how the plant's vehicle is drawn), :mod:`~armftc.campaign.run` (one run and its row),
:mod:`~armftc.campaign.execute` (pool, Parquet, resume), :mod:`~armftc.campaign.ray_backend`,
:mod:`~armftc.campaign.summary`, :mod:`~armftc.campaign.plots`,
:mod:`~armftc.campaign.recording` (all flown paths in one .rrd).
"""

from armftc.campaign.execute import load_results, run_campaign
from armftc.campaign.spec import CampaignSpec, load_spec
from armftc.campaign.summary import summarize, summary_markdown, wilson_interval

__all__ = ["CampaignSpec", "load_spec", "run_campaign", "load_results", "summarize",
           "summary_markdown", "wilson_interval"]

"""Run layer: the episode loop, metrics, episode files, plots and recordings."""

from localmotion.run.episode import EpisodeEnd, EpisodeResult, run_episode
from localmotion.run.log import LOG_COLUMNS, EpisodeLog, json_safe
from localmotion.run.metrics import episode_metrics
from localmotion.run.runs import PreparedRun, prepare_run

__all__ = [
    "LOG_COLUMNS",
    "EpisodeEnd",
    "EpisodeLog",
    "EpisodeResult",
    "PreparedRun",
    "episode_metrics",
    "json_safe",
    "prepare_run",
    "run_episode",
]

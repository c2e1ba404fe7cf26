"""Run layer: the episode loop, metrics and episode files."""

from localmotion.run.episode import EpisodeEnd, EpisodeResult, run_episode
from localmotion.run.log import LOG_COLUMNS, EpisodeLog, json_safe
from localmotion.run.metrics import episode_metrics

__all__ = [
    "LOG_COLUMNS",
    "EpisodeEnd",
    "EpisodeLog",
    "EpisodeResult",
    "episode_metrics",
    "json_safe",
    "run_episode",
]

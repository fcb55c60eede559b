"""Analysis of trial logs: segmentation, the paper's metrics (Section 5.2), repeated-measures statistics."""

from ._validate import MetricsError
from .metrics import METRIC_UNITS, PAPER_METRICS, MetricParams, metrics
from .segment import Segment, Segmentation, SegmentParams, segment, shade_segments
from .stats import repeated_measures

__all__ = [
    "METRIC_UNITS",
    "PAPER_METRICS",
    "MetricParams",
    "MetricsError",
    "Segment",
    "SegmentParams",
    "Segmentation",
    "metrics",
    "repeated_measures",
    "segment",
    "shade_segments",
]

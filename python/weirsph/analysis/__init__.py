"""Runs read back and measured: :class:`Result` and :class:`Frame` (:mod:`.result`), windows
and averages of series (:mod:`.series`), the snapshot estimators (:mod:`.estimators`), the
kernel interpolator (:mod:`.interpolate`), what a run's scene says about its geometry
(:mod:`.geometry`) and measurements of whole runs (:mod:`.measures`)."""

from .result import Frame, Result

__all__ = ["Frame", "Result"]

"""Studies made of many runs: :mod:`.rating` (the sharp-crested weir's rating curve) and
:mod:`.accuracy_cost` (each benchmark case's error against CPU time).  Each makes
:class:`weirsph.runs.Task` objects that carry its own measure and runs them with
:func:`weirsph.runs.execute`."""

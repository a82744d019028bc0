"""Run files and checkpoints: the HDF5/XDMF writer (:mod:`weirsph.io.output`) and the
restartable state (:mod:`weirsph.io.checkpoint`)."""

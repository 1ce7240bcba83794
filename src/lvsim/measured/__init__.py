"""Measured records: channels, mapping files, file readers (CSV, Parquet, Excel,
TDMS, MF4, MAT, HDF5), phase detection, analysis, synthetic records and the
fit of model parameters to records. Independent of the model except
:mod:`lvsim.measured.synth` and :mod:`lvsim.measured.fit`, which run it."""

"""Studies built on many simulations: sweeps (local and Dask), the paper's
study, rod advice from records and rod tolerances."""

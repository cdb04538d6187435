"""Sweeps: thousands of offline runs over a design of parameters, on the local cores or on a Dask
cluster (``rocker-bogie sweep``). :mod:`.spec` reads the SPEC, :mod:`.run` is one run (a pure
function of the base and the point), :mod:`.engine` runs the batches and keeps the rows,
:mod:`.figures` draws them."""

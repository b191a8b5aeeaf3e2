"""Many runs and their pictures: sweeps, batch runs on Dask, plots and run statistics."""

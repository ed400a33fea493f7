"""Monte Carlo dispersion campaigns without ROS: dispersion files, the in-process closed loop,
the Dask runner, and the statistics and figures of a campaign."""

"""`facelsys sweep` and the engine `facelsys fuzz --jobs` shares: a rule file run over a grid
of cases on a local process pool or a Dask cluster.

`cases` (the grid and the cases' stable ids), `bundle` (the files a case reads, sent with
it), `worker` (one case, the driver's sequence, where the engine runs it), `engine`
(`run_tasks` on a pool or Dask), `preload` (what the pool's server imports and warms once),
`table` (results.parquet and results.csv), `gallery` (index.html), `runner` (checks, resume,
writing as results come back).
"""

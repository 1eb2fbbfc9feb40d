"""What the local pool's server (multiprocessing's forkserver, facelsys.sweep.engine) imports
before it forks any worker: importing this module warms the process (`worker.warm_up`: the
driver, the writers, numba's kernels), so each worker forked from the server starts warm,
sharing those pages, instead of spending half a second of its first case on them. Nothing
else imports it.
"""

from facelsys.sweep.worker import warm_up

warm_up()

"""Design-space sweeps of lead modules, on Dask (optional extra ``snakeik[sweep]``).

* :mod:`~snakeik.sweep.spec` -- sweep spec files (TOML/JSON) and their validation;
* :mod:`~snakeik.sweep.designs` -- :class:`~snakeik.sweep.designs.Design`, its stable key, enumeration;
* :mod:`~snakeik.sweep.targets` -- task regions (target grids);
* :mod:`~snakeik.sweep.metrics` -- each metric as a function usable on its own;
* :mod:`~snakeik.sweep.evaluate` -- one task: designs to result rows;
* :mod:`~snakeik.sweep.execute` -- :func:`~snakeik.sweep.execute.run_sweep`, serial or on Dask;
* :mod:`~snakeik.sweep.store` -- the deduplicating Parquet writer and reader;
* :mod:`~snakeik.sweep.pareto` and :mod:`~snakeik.sweep.report` -- Pareto fronts, figures, tables.

Dask and pyarrow are imported inside the functions that need them, so importing this
package needs numpy only.  The guide is ``docs/sweeps.md``.
"""

from snakeik._lazy import lazy_submodules

__all__: list[str] = []

__getattr__, __dir__ = lazy_submodules(
    __name__, ("spec", "designs", "targets", "metrics", "evaluate", "execute", "store", "pareto", "report")
)

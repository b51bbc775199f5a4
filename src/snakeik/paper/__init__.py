"""Everything that exists to reproduce Omisore et al. (2017), and nothing a library user needs.

* :mod:`~snakeik.paper.printed_tables` -- the paper's Tables 2-5 as printed (package data);
* :mod:`~snakeik.paper.workspace` -- the Table 4 workspace grids, the one batched solve over them and reach;
* :mod:`~snakeik.paper.experiments` -- the experiments as plain data;
* :mod:`~snakeik.paper.reproduce` -- ``snakeik reproduce``: tables and figures side by side.

The library (everything outside ``snakeik.paper`` and ``snakeik.cli``) never imports
this package; ``tests/test_architecture.py`` checks that.
"""

from snakeik._lazy import lazy_submodules

__getattr__, __dir__ = lazy_submodules(__name__, ("printed_tables", "workspace", "experiments", "reproduce"))

"""The paper-table benchmark: named grids of ``rigid dataset`` runs (:mod:`.grids`), reading
them back (:mod:`.collect`), pooled metrics under three readings of success (:mod:`.pool`),
the Markdown tables (:mod:`.tables`, :mod:`.document`), pictures (:mod:`.pictures`,
:mod:`.gallery`), projected cost (:mod:`.cost`) and the runner (:mod:`.run`).
``benchmarks/paper_tables.py`` is the command line."""

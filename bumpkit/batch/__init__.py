"""Batch: a recipe of bumpkit operations over whole asset libraries, incremental, local or on Dask.

Layer: above every library layer (io, mesh, maps, render, verify, bake) and below the CLI. It
imports none of those at module level: the operations a recipe names are handed in by the caller
as an :class:`~bumpkit.batch.graph.Operations` object (the CLI hands in its own commands,
:class:`bumpkit.cli.batch_ops.CliOperations`), so ``bumpkit.batch`` never imports
``bumpkit.cli`` and the CLI's ``batch`` command can import it without a cycle. Dask and the
process pool are imported when a batch runs.

Modules: :mod:`.recipe` (TOML, line numbers), :mod:`.graph` (tasks, dependencies, checks),
:mod:`.manifest` (keys, hashes, the locked manifest), :mod:`.worker` (one task),
:mod:`.execute` (serial, local pool, Dask), :mod:`.report` (JSON and summary).
"""

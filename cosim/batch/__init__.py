"""Batches: many runs of a scenario family, their journal and their tables (docs/formats.md
"Batch file", "Batch results", "The cosim command"). One job per module:

- `batch_file`: the batch file, its checks and the dotted paths into a scenario (`pair_checks`:
  those of `pair_by` and `paired`);
  `sampling`: the distributions, the sampling plans and each run's seed;
  `plan`: every run's values and resolved scenario, written to DIR/scenarios/;
- `engine`: what an engine is (`Engine`); `run_guard`: one run, whatever happens inside it an
  error row, never an exception; `local_engine`: worker processes of our own;
  `dask_engine` (with `scheduler_probe`): the workers of a Dask cluster;
- `journal`: DIR/runs.jsonl; `rows`: the rows as runs finish (journal, progress, periodic
  table); `progress`: the progress lines when stderr is not a terminal; `batch_dir`: the
  output directory's files, the resume check and batch.json;
- `tables`: the runs table, the per-group summary, the driver comparison and their files;
  `paired`: the point-by-point comparison of a paired design; `table_format`: the tables for
  people (headers with units, rounding, columns); `plots`: the figures of `cosim report --plot`;
- `runner`: `run_batch`, the whole batch; `command`: `cosim batch` and `cosim merge`; `report`:
  `cosim report`; `sensitivity`: the PRCC table of `cosim report --sensitivity`;
- `shards`: a batch in shards (`--shard K/N`) and their merge; `cpus`: the CPUs the process
  may use (the default number of local workers).
"""

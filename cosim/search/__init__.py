"""Searches for the worst cases of a scenario family, and the failure probability of a family
with rare failures (docs/formats.md "Search file", "Search results", "Rare failures"). One job
per module:

- `search_file`: the search file (a batch file plus its objective and sampler) and its checks;
  `unit_space`: the unit cube every varied path is searched and estimated in;
- `objective`: what the optimiser is told and how runs rank (collisions worst);
  `study`: the Optuna study, its journal and one seeded sampler per trial (Optuna is imported
  only there);
- `rows`: the rows as runs finish (journal, progress, periodic table); `search_dir`: the output
  directory, the resume check and search.json; `results`: the worst runs and the tables;
  `plots`: the figures; `runner`: `run_search`, generation after generation on a batch engine;
- `rare_event`: importance sampling around the failures found, its interval and the runs it
  saves; `estimate`: `cosim estimate`, its runs on a batch engine;
- `command`: `cosim search` and `cosim estimate`.
"""

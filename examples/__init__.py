"""Examples of planners of one's own, run through the same batches and tables as the QP planner
(docs/extending.md "A planner of your own")."""

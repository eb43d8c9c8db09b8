"""Pure functions of result rows: the ranking rule, task statistics, aggregates, the claims."""

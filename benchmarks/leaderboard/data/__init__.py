"""Value objects, the options, provenance, the hyperparameter table and the result store."""

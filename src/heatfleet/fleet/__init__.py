"""Fleet level (STAR §5.1): logistic tasks, dispatch, multi-AMR evaluation."""

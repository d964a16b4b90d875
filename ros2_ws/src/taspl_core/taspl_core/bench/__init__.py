"""`bench`: the thesis's Gymnasium experiments as a command (grid, table, plots)."""

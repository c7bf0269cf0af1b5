"""`artforms run`: the node processes of a run, its monitor and progress, and the run policy (output directory, domain)."""

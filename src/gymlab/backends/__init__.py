"""Where the runs of an experiment train: the local backend (this process) and Ray, in work units."""

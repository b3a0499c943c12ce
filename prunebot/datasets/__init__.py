"""External vine datasets: readers and evaluations against prunebot's perception."""

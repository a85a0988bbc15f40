"""``make bench``: throughput, scaling, start-up, the study's overheads and memory (see __main__)."""

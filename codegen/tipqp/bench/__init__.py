"""`tipqp bench`: timings of the compiled step and of regeneration, against references (issue 5)."""

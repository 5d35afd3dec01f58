"""Evaluation sessions and reports: trials per condition, sub-stage scores, the paper's table."""

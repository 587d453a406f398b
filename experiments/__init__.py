"""Experiments: study configs, a resumable batched runner and reports (see README.md)."""

"""Tests of the full-pipeline benchmark (dbrp_console/pipeline)."""

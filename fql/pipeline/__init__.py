"""The pipeline, the top layer: ``make reproduce`` (papermill, stamps, locks) and the report."""

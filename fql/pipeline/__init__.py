"""The pipeline, the top layer: ``make reproduce`` (Snakemake runs the notebooks) and the report."""

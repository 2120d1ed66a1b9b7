"""Studies: the computations behind each figure and table (the paper's and those beyond it),
returning data frames; they train through :mod:`fql.storage.store` and never plot."""

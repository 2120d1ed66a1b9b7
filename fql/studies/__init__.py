"""Studies: the computations behind each figure and table (the paper's and those beyond it),
returning data frames (and the report text built from them); they train through
:mod:`fql.storage.store` and never plot."""

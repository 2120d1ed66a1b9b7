"""The figures of every notebook, one module per study, drawn from computed tables (nothing here
trains or simulates): :mod:`.paper` (the paper's figures and ours beside them, notebooks 01-08),
:mod:`.variants` (09-11), :mod:`.durations` (12), :mod:`.readings` (13), :mod:`.walkway` (14).
Style, colours and legends: :mod:`fql.views.style`."""

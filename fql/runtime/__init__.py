"""The runtime, the lowest layer: where work runs and what it draws from, apart from the
equations: the executors (:mod:`fql.runtime.parallel`), the named random streams
(:mod:`fql.runtime.seeding`) and training progress (:mod:`fql.runtime.progress`). It imports
nothing else of the package."""

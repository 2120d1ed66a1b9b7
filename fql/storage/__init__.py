"""Storage: every output path, atomic writers, content digests, trained models on disk and the
cache that reuses them by key. Imports only :mod:`fql.model`."""

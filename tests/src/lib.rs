//! pfman-tests: end-to-end tests of the real binaries (see `tests/`).

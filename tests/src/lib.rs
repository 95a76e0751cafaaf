//! End-to-end tests of the cubist binary live in `tests/tests/`.

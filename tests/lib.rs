//! End-to-end tests of DimRad live in this crate's `tests/` folder.

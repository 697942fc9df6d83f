//! `dimrad`: the DimRad command line.
fn main() {}

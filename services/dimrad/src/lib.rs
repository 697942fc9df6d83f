//! The `dimrad` command line as a library, so that tests drive the very code the
//! binary runs.

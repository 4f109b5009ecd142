//! No code. `feel_unify` depends on crates shared by feel and the Rerun
//! viewer with the features the viewer turns on, so building `feel` without
//! the viewer and then with it compiles polars (and everything else they
//! share) once. See its `Cargo.toml`.

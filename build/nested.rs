//! What the nested `cargo build` of the FMU libraries inherits from the outer build that runs
//! `build.rs`. Included by `build.rs` and, for its unit tests, by the library.

/// Variables the nested build keeps although they belong to the outer cargo: the jobserver
/// (`CARGO_MAKEFLAGS`, and `MAKEFLAGS`/`MFLAGS` when an outer `make` runs cargo), so that the
/// nested build takes its jobs from the outer build's slots instead of starting one job per
/// core on top of them (the outer `-j N` is the number of slots; the nested cargo ignores a
/// `-j` of its own when it has a jobserver); the job-count setting; where cargo keeps its
/// registry; and which zig cargo-zigbuild runs (the Python with `ziglang`, or a zig binary).
pub const KEPT: &[&str] = &[
    "CARGO_MAKEFLAGS",
    "MAKEFLAGS",
    "MFLAGS",
    "CARGO_BUILD_JOBS",
    "CARGO_HOME",
    "CARGO_ZIGBUILD_PYTHON_PATH",
    "CARGO_ZIGBUILD_ZIG_PATH",
];

/// Whether the nested build must not see `key`: what the outer cargo exports to this build
/// script (its profile, target dir, wrappers, flags meant for another crate), except [`KEPT`].
pub fn removed(key: &str) -> bool {
    if KEPT.contains(&key) {
        return false;
    }
    key.starts_with("CARGO_")
        || matches!(
            key,
            "RUSTFLAGS"
                | "RUSTC_WRAPPER"
                | "RUSTC_WORKSPACE_WRAPPER"
                | "RUSTDOCFLAGS"
                | "TARGET"
                | "HOST"
                | "OUT_DIR"
                | "PROFILE"
                | "OPT_LEVEL"
                | "DEBUG"
                | "NUM_JOBS"
                | "RUSTC"
                | "RUSTDOC"
        )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_jobserver_and_the_job_count_reach_the_nested_build() {
        for key in [
            "CARGO_MAKEFLAGS",
            "MAKEFLAGS",
            "MFLAGS",
            "CARGO_BUILD_JOBS",
            "CARGO_HOME",
            "CARGO_ZIGBUILD_PYTHON_PATH",
            "CARGO_ZIGBUILD_ZIG_PATH",
        ] {
            assert!(!removed(key), "{key} must pass through");
        }
    }

    #[test]
    fn the_outer_builds_own_configuration_does_not() {
        for key in [
            "CARGO_TARGET_DIR",
            "CARGO_PRIMARY_PACKAGE",
            "CARGO_MANIFEST_DIR",
            "CARGO_ENCODED_RUSTFLAGS",
            "CARGO_PROFILE_RELEASE_DEBUG",
            "RUSTFLAGS",
            "RUSTC_WRAPPER",
            "OUT_DIR",
            "PROFILE",
            "NUM_JOBS",
        ] {
            assert!(removed(key), "{key} must be removed");
        }
        assert!(!removed("PATH") && !removed("HOME"));
    }
}

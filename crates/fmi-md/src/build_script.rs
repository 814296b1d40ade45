//! What an FMU crate's `build.rs` does: generate the variable table from its model description.

use std::path::{Path, PathBuf};

/// Reads `modelDescription/<model_identifier>.xml` of the workspace whose crate lives at
/// `manifest_dir` (two levels below the root), checks it, and writes
/// `$OUT_DIR/model_description.rs` for `include!`. Panics with the checker's message, which is
/// how a build script reports an error.
pub fn generate_variable_table(manifest_dir: &str, model_identifier: &str) {
    let xml = Path::new(manifest_dir)
        .join("../../modelDescription")
        .join(format!("{model_identifier}.xml"));
    println!("cargo:rerun-if-changed={}", xml.display());
    let md = crate::load(&xml).unwrap_or_else(|e| panic!("{e}"));
    if md.model_identifier != model_identifier {
        panic!(
            "{}: modelIdentifier is {:?}, expected {model_identifier:?}",
            xml.display(),
            md.model_identifier
        );
    }
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    std::fs::write(
        out.join("model_description.rs"),
        crate::codegen::generate_rust(&md),
    )
    .unwrap_or_else(|e| panic!("cannot write the generated variable table: {e}"));
}

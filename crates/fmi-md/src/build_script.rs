//! What a `build.rs` does with a model description: an FMU crate generates its variable table,
//! a model crate its defaults (the start values).

use std::path::{Path, PathBuf};

/// Reads `modelDescription/<model_identifier>.xml` of the workspace whose crate lives at
/// `manifest_dir` (two levels below the root), checks it, and writes
/// `$OUT_DIR/model_description.rs` for `include!`. Panics with the checker's message, which is
/// how a build script reports an error.
pub fn generate_variable_table(manifest_dir: &str, model_identifier: &str) {
    let md = load(manifest_dir, model_identifier);
    write_out("model_description.rs", &crate::codegen::generate_rust(&md));
}

/// Like [`generate_variable_table`], but writes only the start values, as
/// `$OUT_DIR/<model_identifier>_start.rs` (see [`crate::codegen::generate_start_values`]), for
/// a model crate whose defaults are the FMU's start values.
pub fn generate_start_values(manifest_dir: &str, model_identifier: &str) {
    let md = load(manifest_dir, model_identifier);
    write_out(
        &format!("{model_identifier}_start.rs"),
        &crate::codegen::generate_start_values(&md),
    );
}

fn load(manifest_dir: &str, model_identifier: &str) -> crate::CheckedDescription {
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
    md
}

fn write_out(file: &str, code: &str) {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    std::fs::write(out.join(file), code)
        .unwrap_or_else(|e| panic!("cannot write the generated {file}: {e}"));
}

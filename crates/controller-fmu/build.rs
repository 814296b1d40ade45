//! Generates the variable table from `modelDescription/CraneController.xml`, the single source of truth
//! for value references, names, causality and start values.
//!
//! With a `mutant-*` feature (tests only: a deliberately wrong controller that `verify` must
//! catch) the library answers to the GUID in `CRANE_DOBC_MUTANT_GUID` instead of the
//! description's, so a mutant repacked with the unchanged reference material cannot be taken
//! for the real FMU by an importer that caches by GUID.

fn main() {
    fmi_md::build_script::generate_variable_table(env!("CARGO_MANIFEST_DIR"), "CraneController");
    println!("cargo:rerun-if-env-changed=CRANE_DOBC_MUTANT_GUID");
    if std::env::var_os("CARGO_FEATURE_VERIFY_MUTANT").is_some() {
        let guid = std::env::var("CRANE_DOBC_MUTANT_GUID").unwrap_or_else(|_| {
            panic!(
                "a mutant-* feature needs CRANE_DOBC_MUTANT_GUID, the GUID of the mutant's archive"
            )
        });
        let out =
            std::path::PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"))
                .join("model_description.rs");
        let code = std::fs::read_to_string(&out).expect("the generated table");
        let line = code
            .lines()
            .find(|l| l.trim_start().starts_with("guid: "))
            .expect("the generated table has a guid");
        let code = code.replacen(line, &format!("    guid: {guid:?},"), 1);
        std::fs::write(&out, code).expect("the generated table is writable");
    }
}

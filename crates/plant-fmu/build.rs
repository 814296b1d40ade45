//! Generates the variable table from `modelDescription/CranePlant.xml`, the single source of truth
//! for value references, names, causality and start values.

fn main() {
    fmi_md::build_script::generate_variable_table(env!("CARGO_MANIFEST_DIR"), "CranePlant");
}

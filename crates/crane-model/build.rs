//! Writes the start values of both FMUs' model descriptions for `include!`, so that
//! `ControllerParams::default` and `PlantParams::default` are the XML's start values, written
//! once.

fn main() {
    for model in ["CraneController", "CranePlant"] {
        fmi_md::build_script::generate_start_values(env!("CARGO_MANIFEST_DIR"), model);
    }
}

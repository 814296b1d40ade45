//! Every `[min, max]` of modelDescription/CranePlant.xml is what the FMU accepts.

#[test]
fn each_declared_bound_is_accepted_and_the_next_value_beyond_it_refused() {
    let xml = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../modelDescription/CranePlant.xml"
    );
    let tried = fmi_export_testkit::fmu_checks::declared_ranges_hold::<crane_plant_fmu::CranePlant>(
        xml.as_ref(),
    );
    println!("{tried} values tried at the declared bounds");
    assert!(tried > 0);
}

//! Compiles the variadic logger shim: stable Rust cannot define a C-variadic function, and
//! calling a fixed-arity one through the variadic `fmi2CallbackLogger` type is undefined.

fn main() {
    println!("cargo:rerun-if-changed=src/logger_shim.c");
    cc::Build::new()
        .file("src/logger_shim.c")
        .warnings(true)
        .extra_warnings(true)
        .warnings_into_errors(true)
        .compile("fmi_export_testkit_logger_shim");
}

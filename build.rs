//! Builds the FMU cdylibs and packs them, with their model descriptions and documentation, into
//! `target/fmu/<modelIdentifier>.fmu`; then packs the two FMUs into the SSP 1.0 system
//! `target/fmu/CraneSystem.ssp` (see [`SSP_NAME`]).
//!
//! The cdylibs are built by a nested `cargo build --release` with its own target directory, so
//! it never waits on the lock of the build that runs this script, and always in release mode:
//! an FMU is a deliverable, whatever profile the outer build uses.

use std::path::{Path, PathBuf};
use std::process::Command;

#[path = "build/nested.rs"]
mod nested;

/// The FMUs of this workspace: (modelIdentifier, package that builds its cdylib).
const FMUS: &[(&str, &str)] = &[
    ("CraneController", "crane-controller-fmu"),
    ("CranePlant", "crane-plant-fmu"),
];

/// Inputs of the nested build and of the packing; any change repacks.
const WATCHED: &[&str] = &[
    "build",
    "crates/crane-model",
    "crates/fmi-export",
    "crates/fmi-md",
    "crates/controller-fmu",
    "crates/plant-fmu",
    "modelDescription",
    "Cargo.lock",
];

fn main() {
    if let Err(e) = run() {
        // A build script reports failure by panicking; the message is what the user sees.
        panic!("packing the FMUs failed: {e}");
    }
}

fn run() -> Result<(), String> {
    let root = PathBuf::from(env("CARGO_MANIFEST_DIR")?);
    for w in WATCHED {
        println!("cargo:rerun-if-changed={}", root.join(w).display());
    }
    let target = target_dir()?;
    let fmu_dir = target.join("fmu");
    println!("cargo:rustc-env=CRANE_FMU_DIR={}", fmu_dir.display());

    let build_dir = target.join("fmu-build");
    build_cdylibs(&root, &build_dir)?;
    for (id, package) in FMUS {
        let lib = build_dir
            .join("release")
            .join(format!("lib{}.so", package.replace('-', "_")));
        pack(&root, id, &lib, &fmu_dir.join(format!("{id}.fmu")))?;
    }
    pack_ssp(&root, &fmu_dir)
}

/// The SSP system: `target/fmu/<SSP_NAME>.ssp`.
const SSP_NAME: &str = "CraneSystem";

/// (element, variable) at one end of a connection.
type Endpoint = (&'static str, &'static str);

/// Plant measurements to the controller, force to the plant: (from element, variable) ->
/// (to element, variable). Names are checked against the model descriptions by `fmi_md::ssp`.
const SSP_CONNECTIONS: &[(Endpoint, Endpoint)] = &[
    (("plant", "x"), ("controller", "x")),
    (("plant", "x_dot"), ("controller", "x_dot")),
    (("plant", "theta"), ("controller", "theta")),
    (("plant", "theta_dot"), ("controller", "theta_dot")),
    (("controller", "F"), ("plant", "F")),
];

/// Scenario G1 of controller.md section 7 with the published exponent rule (Table 1) and the
/// disturbance sampled and held per step (what reproduces the paper's tables); every other
/// parameter keeps the start value of its model description.
const SSP_PARAMETER_SET: &str = "G1";
const SSP_CONTROLLER_PARAMETERS: &[(&str, &str)] =
    &[("exponent_rule", "2"), ("m", "12"), ("p_d", "15")];
const SSP_PLANT_PARAMETERS: &[(&str, &str)] =
    &[("disturbance", "1"), ("m", "12"), ("disturbance_hold", "1")];

/// The other paper scenarios as standalone parameter sets, written next to the SSP as
/// `target/fmu/<SSP_NAME>_<set>_<component>.ssv` (G1's too), with the same published rule and
/// held disturbance: FMPy's `simulate_ssp` ignores the SSD's bindings, so a caller passes one
/// of these as its `parameter_set` (README, "Using the FMUs elsewhere").
type ParameterSet = (
    &'static str,
    &'static [(&'static str, &'static str)],
    &'static [(&'static str, &'static str)],
);
const SSV_SETS: &[ParameterSet] = &[
    (
        SSP_PARAMETER_SET,
        SSP_CONTROLLER_PARAMETERS,
        SSP_PLANT_PARAMETERS,
    ),
    (
        "G2_1",
        &[("exponent_rule", "2"), ("m", "16"), ("p_d", "10")],
        &[("disturbance", "2"), ("m", "16"), ("disturbance_hold", "1")],
    ),
    (
        "G2_2",
        &[("exponent_rule", "2"), ("m", "16"), ("p_d", "10")],
        &[("disturbance", "3"), ("m", "16"), ("disturbance_hold", "1")],
    ),
];

/// Generates SystemStructure.ssd and the .ssv parameter sets from the checked model
/// descriptions and packs them with the FMUs just written.
fn pack_ssp(root: &Path, fmu_dir: &Path) -> Result<(), String> {
    let load = |id: &str| {
        fmi_md::load(&root.join("modelDescription").join(format!("{id}.xml")))
            .map_err(|e| e.to_string())
    };
    let read = |id: &str| {
        let path = fmu_dir.join(format!("{id}.fmu"));
        std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))
    };
    let (ctrl, plant) = (load("CraneController")?, load("CranePlant")?);
    let (ctrl_fmu, plant_fmu) = (read("CraneController")?, read("CranePlant")?);
    // The controller and plant elements with one parameter set's values.
    let components = |ctrl_params, plant_params| {
        [
            fmi_md::ssp::Component {
                name: "controller",
                md: &ctrl,
                parameters: ctrl_params,
            },
            fmi_md::ssp::Component {
                name: "plant",
                md: &plant,
                parameters: plant_params,
            },
        ]
    };
    let ssp_components = components(SSP_CONTROLLER_PARAMETERS, SSP_PLANT_PARAMETERS);
    let connections: Vec<fmi_md::ssp::Connection> = SSP_CONNECTIONS
        .iter()
        .map(|&(from, to)| fmi_md::ssp::Connection { from, to })
        .collect();
    let system = fmi_md::ssp::System {
        name: SSP_NAME,
        description: "Anti-sway crane: CraneController (DOBC, Wu, Xu and He 2020) in closed loop \
                      with CranePlant, scenario G1 (m 12 kg, p_d 15 m, d = 5 sin(0.4 pi t), \
                      sampled and held per step, published exponent rule)",
        parameter_set: SSP_PARAMETER_SET,
        components: &ssp_components,
        connections: &connections,
        default_experiment: fmi_md::ssp::Experiment::of(&ctrl),
        generation_tool: "crane-dobc-fmu build.rs",
    };
    let out = fmu_dir.join(format!("{SSP_NAME}.ssp"));
    fmi_md::ssp::write(
        &out,
        &system,
        &[("CraneController", &ctrl_fmu), ("CranePlant", &plant_fmu)],
    )
    .map_err(|e| e.to_string())?;
    // The standalone parameter sets, generated (and checked against the model descriptions)
    // by the same code as the SSP's own.
    for &(set, ctrl_params, plant_params) in SSV_SETS {
        let set_components = components(ctrl_params, plant_params);
        let sys = fmi_md::ssp::System {
            parameter_set: set,
            components: &set_components,
            ..system
        };
        let generated = fmi_md::ssp::generate(&sys).map_err(|e| e.to_string())?;
        for (path, text) in &generated.ssv {
            let file = path.rsplit('/').next().unwrap_or(path);
            let dest = fmu_dir.join(format!("{SSP_NAME}_{file}"));
            std::fs::write(&dest, text).map_err(|e| format!("{}: {e}", dest.display()))?;
        }
    }
    Ok(())
}

fn env(name: &str) -> Result<String, String> {
    std::env::var(name).map_err(|_| format!("cargo did not set {name}"))
}

/// The outer build's target directory: `OUT_DIR` is `<target>/<profile>/build/<pkg>-<hash>/out`.
fn target_dir() -> Result<PathBuf, String> {
    let out = PathBuf::from(env("OUT_DIR")?);
    out.ancestors()
        .nth(4)
        .map(Path::to_path_buf)
        .ok_or_else(|| format!("unexpected OUT_DIR layout: {}", out.display()))
}

fn build_cdylibs(root: &Path, build_dir: &Path) -> Result<(), String> {
    let cargo = env("CARGO")?;
    let mut cmd = Command::new(cargo);
    cmd.current_dir(root)
        .args(["build", "--release", "--target-dir"])
        .arg(build_dir);
    for (_, package) in FMUS {
        cmd.args(["-p", package]);
    }
    // The outer cargo exports its own configuration to build scripts; the nested build must
    // not inherit it, but it must keep the jobserver (see `nested::KEPT`).
    for (key, _) in std::env::vars_os() {
        let key = key.to_string_lossy();
        if nested::removed(&key) {
            cmd.env_remove(key.as_ref());
        }
    }
    // Shown by `cargo build -vv`: the jobserver the nested build shares with this one.
    println!(
        "nested FMU build of {}: jobserver CARGO_MAKEFLAGS={:?} MAKEFLAGS={:?} (outer NUM_JOBS={:?})",
        FMUS.iter().map(|(_, p)| *p).collect::<Vec<_>>().join(" "),
        std::env::var("CARGO_MAKEFLAGS").ok(),
        std::env::var("MAKEFLAGS").ok(),
        std::env::var("NUM_JOBS").ok()
    );
    let status = cmd
        .status()
        .map_err(|e| format!("cannot run cargo for the FMU libraries: {e}"))?;
    if !status.success() {
        return Err(format!(
            "cargo build of the FMU libraries failed ({status})"
        ));
    }
    Ok(())
}

fn pack(root: &Path, id: &str, lib: &Path, out: &Path) -> Result<(), String> {
    let read = |path: &Path| std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()));
    let xml_path = root.join("modelDescription").join(format!("{id}.xml"));
    let md = fmi_md::load(&xml_path).map_err(|e| e.to_string())?;
    let xml = read(&xml_path)?;
    let docs = root.join("modelDescription").join("documentation");
    let template_path = docs.join(format!("{id}.html"));
    let template = String::from_utf8(read(&template_path)?)
        .map_err(|e| format!("{}: {e}", template_path.display()))?;
    let html = fmi_md::docs::render(&template, &md)
        .map_err(|e| format!("{}: {e}", template_path.display()))?;
    // Both pages link this one stylesheet, so it sits next to each index.html.
    let style = read(&docs.join("style.css"))?;
    let so = read(lib)?;
    let entries = [
        fmi_md::pack::Entry {
            path: "modelDescription.xml".into(),
            contents: &xml,
            mode: 0o644,
        },
        fmi_md::pack::Entry {
            path: format!("binaries/linux64/{id}.so"),
            contents: &so,
            mode: 0o755,
        },
        fmi_md::pack::Entry {
            path: "documentation/index.html".into(),
            contents: html.as_bytes(),
            mode: 0o644,
        },
        fmi_md::pack::Entry {
            path: "documentation/style.css".into(),
            contents: &style,
            mode: 0o644,
        },
    ];
    fmi_md::pack::write_archive(out, &entries).map_err(|e| e.to_string())
}

//! Builds the FMU cdylibs and packs them, with their model descriptions and documentation, into
//! `target/fmu/<modelIdentifier>.fmu`; then packs the two FMUs into the SSP 1.0 system
//! `target/fmu/CraneSystem.ssp` (see [`SSP_NAME`]), and writes the FMI 3.0 model descriptions
//! generated from the 2.0 ones to `target/fmu/fmi3/` (see [`write_fmi3_descriptions`]).
//!
//! The cdylibs are built by a nested `cargo zigbuild --release --target
//! x86_64-unknown-linux-gnu.2.17` (zig as the linker, glibc 2.17's symbol versions, see
//! [`fmi_md::platform`]) with its own target directory, so it never waits on the lock of the
//! build that runs this script, and always in release mode: an FMU is a deliverable, whatever
//! profile the outer build uses. `cargo-zigbuild` and zig (PyPI `ziglang`) come from the project
//! venv (`scripts/setup-python.sh`); without them the build fails and says how to get them,
//! unless `CRANE_FMU_NATIVE_LINK=1` asks for natively linked binaries (then the build output
//! and the pages say so).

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
    "crates/fmi-vocab",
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

    write_released(&root)?;

    // The packer's platform: any other target is refused (no standard library for it here).
    let binaries = fmi_md::platform::binaries_folder(&env("TARGET")?).map_err(|e| e.to_string())?;
    let build_dir = target.join("fmu-build");
    let (linking, release_dir) = build_cdylibs(&root, &build_dir)?;
    let stamp = generation_stamp(&root)?;
    for (id, package) in FMUS {
        let lib = release_dir.join(format!("lib{}.so", package.replace('-', "_")));
        let packing = Packing {
            binaries,
            linking: &linking,
            stamp: &stamp,
        };
        pack(
            &root,
            id,
            &lib,
            &fmu_dir.join(format!("{id}.fmu")),
            &packing,
        )?;
    }
    write_fmi3_descriptions(&root, &fmu_dir, &stamp)?;
    let binaries3 =
        fmi_md::platform::binaries_folder_fmi3(&env("TARGET")?).map_err(|e| e.to_string())?;
    let packing3 = Packing {
        binaries: binaries3,
        linking: &linking,
        stamp: &stamp,
    };
    pack_fmi3(&root, &fmu_dir, &release_dir, &packing3)?;
    pack_ssp(&root, &fmu_dir)
}

/// The FMI 3.0 archives `target/fmu/fmi3/<modelIdentifier>.fmu`: the 3.0 description that
/// [`write_fmi3_descriptions`] wrote, the same library as the 2.0 archive (one cdylib
/// exports both `fmi2*` and `fmi3*`, docs/fmi.md) under `binaries/x86_64-linux/`, and the
/// documentation page rendered for 3.0 from the same template as the 2.0 page.
fn pack_fmi3(
    root: &Path,
    fmu_dir: &Path,
    release_dir: &Path,
    packing: &Packing,
) -> Result<(), String> {
    let read = |path: &Path| std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()));
    let dir = fmu_dir.join("fmi3");
    let docs = root.join("modelDescription").join("documentation");
    let style = read(&docs.join("style.css"))?;
    for (id, package) in FMUS {
        let xml = read(&dir.join(format!("{id}.modelDescription.xml")))?;
        let so = read(&release_dir.join(format!("lib{}.so", package.replace('-', "_"))))?;
        let source = root.join("modelDescription").join(format!("{id}.xml"));
        let md = fmi_md::load(&source).map_err(|e| e.to_string())?;
        let d = fmi_md::fmi3::derive(&md).map_err(|e| e.to_string())?;
        let template_path = docs.join(format!("{id}.html"));
        let template = String::from_utf8(read(&template_path)?)
            .map_err(|e| format!("{}: {e}", template_path.display()))?;
        let so_path = format!("{}/{id}.so", packing.binaries);
        let html = fmi_md::docs::render_fmi3(&template, &d)
            .and_then(|page| fmi_md::platform::fill_page(&page, packing.linking, &so_path))
            .map_err(|e| format!("{} (FMI 3.0 page): {e}", template_path.display()))?;
        let out = dir.join(format!("{id}.fmu"));
        let material = reference_material(root, id)?;
        write_fmu(&out, &xml, (&so_path, &so), &html, &style, &material)?;
    }
    Ok(())
}

/// The FMI 3.0 model descriptions, generated from the FMI 2.0 ones by `fmi_md::fmi3` and
/// stamped like them: `target/fmu/fmi3/<modelIdentifier>.modelDescription.xml` (packed into
/// the 3.0 archives by [`pack_fmi3`]).
fn write_fmi3_descriptions(
    root: &Path,
    fmu_dir: &Path,
    (tool, date): &(String, String),
) -> Result<(), String> {
    let dir = fmu_dir.join("fmi3");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for (id, _) in FMUS {
        let source = root.join("modelDescription").join(format!("{id}.xml"));
        let md = fmi_md::load(&source).map_err(|e| e.to_string())?;
        let xml = fmi_md::fmi3::derive(&md)
            .and_then(|d| fmi_md::pack::stamp_generation(&d.xml(), tool, date))
            .map_err(|e| format!("{}: FMI 3.0 description: {e}", source.display()))?;
        let dest = dir.join(format!("{id}.modelDescription.xml"));
        std::fs::write(&dest, xml).map_err(|e| format!("{}: {e}", dest.display()))?;
    }
    Ok(())
}

/// Embeds the record of released model descriptions (`modelDescription/released/*.xml` and its
/// `index.toml`) into the master as `$OUT_DIR/released.rs`, which `src/saved.rs` includes: a
/// saved run names the GUIDs of its FMUs, and these files give the start values behind a GUID.
fn write_released(root: &Path) -> Result<(), String> {
    let dir = root.join("modelDescription").join("released");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "xml"))
        .collect();
    files.sort();
    let mut out = String::from(
        "/// (file name, model description) of every released FMU, generated by build.rs.\n\
         pub const RELEASED: &[(&str, &str)] = &[\n",
    );
    for f in &files {
        let name = f
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        out.push_str(&format!(
            "    ({name:?}, include_str!({:?})),\n",
            f.display().to_string()
        ));
    }
    out.push_str("];\n");
    out.push_str(&format!(
        "/// `modelDescription/released/index.toml`.\npub const INDEX: &str = include_str!({:?});\n",
        dir.join("index.toml").display().to_string()
    ));
    let dest = PathBuf::from(env("OUT_DIR")?).join("released.rs");
    std::fs::write(&dest, out).map_err(|e| format!("{}: {e}", dest.display()))
}

/// What every packed FMU shares: its binaries folder, how its library was linked, and the
/// `generationTool`/`generationDateAndTime` its model description is stamped with.
struct Packing<'a> {
    binaries: &'a str,
    linking: &'a fmi_md::platform::Linking,
    stamp: &'a (String, String),
}

/// (generationTool, generationDateAndTime): this package's name and version, and the date of
/// `SOURCE_DATE_EPOCH`, else of the last commit, else `fmi_md::pack::FALLBACK_EPOCH`; never
/// the build's clock. Reruns when the commit changes.
fn generation_stamp(root: &Path) -> Result<(String, String), String> {
    println!("cargo:rerun-if-env-changed=SOURCE_DATE_EPOCH");
    let git = |args: &[&str]| {
        Command::new("git")
            .arg("-C")
            .arg(root)
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .and_then(|o| String::from_utf8(o.stdout).ok())
            .map(|s| s.trim().to_owned())
            .filter(|s| !s.is_empty())
    };
    // HEAD, the branch it points to and packed-refs: a commit changes one of them.
    let mut watched = vec!["HEAD".to_owned(), "packed-refs".to_owned()];
    watched.extend(git(&["symbolic-ref", "-q", "HEAD"]));
    for name in watched {
        if let Some(path) = git(&["rev-parse", "--path-format=absolute", "--git-path", &name]) {
            println!("cargo:rerun-if-changed={path}");
        }
    }
    let sde = std::env::var("SOURCE_DATE_EPOCH").ok();
    let commit = git(&["log", "-1", "--format=%ct"]);
    let (epoch, source) = fmi_md::pack::generation_epoch(sde.as_deref(), commit.as_deref())
        .map_err(|e| e.to_string())?;
    let date = fmi_md::pack::date_time(epoch);
    println!("model descriptions dated {date}, from {source}");
    Ok((
        format!("crane-dobc-fmu {}", env("CARGO_PKG_VERSION")?),
        date,
    ))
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

/// The outer build's target directory: `OUT_DIR` is `<target>/<profile>/build/<pkg>-<hash>/out`,
/// or `<target>/<triple>/<profile>/build/...` when the build names its target (as `maturin
/// --zig` does for the wheel): the FMUs are the same either way, so both share `<target>/fmu`
/// and one nested build.
fn target_dir() -> Result<PathBuf, String> {
    let out = PathBuf::from(env("OUT_DIR")?);
    let dir = out
        .ancestors()
        .nth(4)
        .ok_or_else(|| format!("unexpected OUT_DIR layout: {}", out.display()))?;
    let triple = env("TARGET")?;
    Ok(match dir.parent() {
        Some(parent) if dir.file_name().is_some_and(|n| n == triple.as_str()) => parent,
        _ => dir,
    }
    .to_path_buf())
}

/// Where the project venv keeps `cargo-zigbuild` and the Python with `ziglang`
/// (`scripts/setup-python.sh`).
fn venv_tool(root: &Path, name: &str) -> Option<PathBuf> {
    let p = root.join(".venv").join("bin").join(name);
    p.is_file().then_some(p)
}

/// `cargo-zigbuild`: `CARGO_ZIGBUILD` if set, else the project venv's, else one on `PATH`.
fn find_zigbuild(root: &Path) -> Option<PathBuf> {
    println!("cargo:rerun-if-env-changed=CARGO_ZIGBUILD");
    if let Some(p) = std::env::var_os("CARGO_ZIGBUILD") {
        return Some(PathBuf::from(p));
    }
    venv_tool(root, "cargo-zigbuild").or_else(|| {
        std::env::var_os("PATH").and_then(|paths| {
            std::env::split_paths(&paths)
                .map(|d| d.join("cargo-zigbuild"))
                .find(|p| p.is_file())
        })
    })
}

/// The build machine's glibc version ("2.36"), for a natively linked build's statement.
fn host_glibc() -> String {
    Command::new("getconf")
        .arg("GNU_LIBC_VERSION")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .and_then(|s| s.split_whitespace().nth(1).map(str::to_owned))
        .unwrap_or_else(|| "of the build machine".to_owned())
}

/// Builds the cdylibs; returns how they were linked and the folder they are in.
fn build_cdylibs(
    root: &Path,
    build_dir: &Path,
) -> Result<(fmi_md::platform::Linking, PathBuf), String> {
    use fmi_md::platform::{FMU_TARGET, GLIBC_FLOOR, Linking, NATIVE_LINK_VAR};
    println!("cargo:rerun-if-env-changed={NATIVE_LINK_VAR}");
    let native = match std::env::var(NATIVE_LINK_VAR).as_deref() {
        Ok("1") => true,
        Ok("0") | Err(_) => false,
        Ok(other) => {
            return Err(format!(
                "{NATIVE_LINK_VAR}={other:?}: set it to 1 or leave it unset"
            ));
        }
    };
    let (mut cmd, linking, release_dir) = if native {
        let linking = Linking::Native {
            glibc: host_glibc(),
        };
        println!(
            "cargo:warning=the FMU binaries are linked natively ({NATIVE_LINK_VAR}=1): {}",
            linking.summary()
        );
        let mut cmd = Command::new(env("CARGO")?);
        cmd.arg("build");
        (cmd, linking, build_dir.join("release"))
    } else {
        let zigbuild = find_zigbuild(root).ok_or_else(|| {
            format!(
                "cargo-zigbuild is not installed: the FMU binaries are linked by zig against \
                 glibc {GLIBC_FLOOR} (target {FMU_TARGET}). Run `bash scripts/setup-python.sh` \
                 (installs the pinned ziglang and cargo-zigbuild of fmu-tests/requirements.txt \
                 into .venv), or set CARGO_ZIGBUILD to a cargo-zigbuild; or set \
                 {NATIVE_LINK_VAR}=1 for binaries linked against this machine's glibc {} that \
                 load only on that glibc or newer",
                host_glibc()
            )
        })?;
        let mut cmd = Command::new(&zigbuild);
        cmd.args(["zigbuild", "--target", FMU_TARGET]);
        // zig comes from PyPI's ziglang, run by the venv's Python unless the caller set one.
        if std::env::var_os("CARGO_ZIGBUILD_PYTHON_PATH").is_none()
            && let Some(py) = venv_tool(root, "python")
        {
            cmd.env("CARGO_ZIGBUILD_PYTHON_PATH", py);
        }
        let triple = FMU_TARGET.split('.').next().unwrap_or(FMU_TARGET);
        println!(
            "linking the FMU binaries with zig ({}): {}",
            zigbuild.display(),
            Linking::Glibc217.summary()
        );
        (
            cmd,
            Linking::Glibc217,
            build_dir.join(triple).join("release"),
        )
    };
    cmd.current_dir(root)
        .args(["--release", "--target-dir"])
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
    // The same source in another folder must give the same bytes: the checkout and the
    // nested target folder are not written into the binaries (panic locations of generated
    // files name the OUT_DIR).
    let mut flags = format!(
        "--remap-path-prefix={}=/crane-dobc-fmu\x1f--remap-path-prefix={}=/fmu-build",
        root.display(),
        build_dir.display()
    );
    if let Some(home) = std::env::var_os("CARGO_HOME")
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".cargo").into_os_string()))
    {
        flags.push_str(&format!(
            "\x1f--remap-path-prefix={}=/cargo",
            Path::new(&home).display()
        ));
    }
    cmd.env("CARGO_ENCODED_RUSTFLAGS", flags);
    let started = std::time::Instant::now();
    let status = cmd
        .status()
        .map_err(|e| format!("cannot run the build of the FMU libraries: {e}"))?;
    if !status.success() {
        return Err(format!("the build of the FMU libraries failed ({status})"));
    }
    // In target/release/build/crane-dobc-fmu-*/output: what the nested build cost.
    println!("nested FMU build: {:.1} s", started.elapsed().as_secs_f64());
    Ok((linking, release_dir))
}

fn pack(root: &Path, id: &str, lib: &Path, out: &Path, packing: &Packing) -> Result<(), String> {
    let read = |path: &Path| std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()));
    let xml_path = root.join("modelDescription").join(format!("{id}.xml"));
    let md = fmi_md::load(&xml_path).map_err(|e| e.to_string())?;
    let source =
        String::from_utf8(read(&xml_path)?).map_err(|e| format!("{}: {e}", xml_path.display()))?;
    let (tool, date) = packing.stamp;
    let xml = fmi_md::pack::stamp_generation(&source, tool, date)
        .map_err(|e| format!("{}: {e}", xml_path.display()))?;
    let so_path = format!("{}/{id}.so", packing.binaries);
    let docs = root.join("modelDescription").join("documentation");
    let template_path = docs.join(format!("{id}.html"));
    let template = String::from_utf8(read(&template_path)?)
        .map_err(|e| format!("{}: {e}", template_path.display()))?;
    let html = fmi_md::docs::render(&template, &md)
        .and_then(|page| fmi_md::platform::fill_page(&page, packing.linking, &so_path))
        .map_err(|e| format!("{}: {e}", template_path.display()))?;
    // Both pages link this one stylesheet, so it sits next to each index.html.
    let style = read(&docs.join("style.css"))?;
    let so = read(lib)?;
    let material = reference_material(root, id)?;
    write_fmu(
        out,
        xml.as_bytes(),
        (&so_path, &so),
        &html,
        &style,
        &material,
    )
}

/// The committed reference material of `id`: every file below
/// `modelDescription/reference/<id>/`, which mirrors the archive (FMI-LS-REF's
/// `extra/org.fmi-standard.fmi-ls-ref/` and `documentation/fmi-ls-ref.html`), as (archive
/// path, bytes) in path order, so the same files always give the same archive. It is
/// generated once by `scripts/reference-material.py` and packed as it is: the build needs no
/// Python.
fn reference_material(root: &Path, id: &str) -> Result<Vec<(String, Vec<u8>)>, String> {
    fn walk(dir: &Path, prefix: &str, out: &mut Vec<(String, Vec<u8>)>) -> Result<(), String> {
        let mut entries: Vec<_> = std::fs::read_dir(dir)
            .map_err(|e| format!("{}: {e}", dir.display()))?
            .collect::<Result<_, _>>()
            .map_err(|e| format!("{}: {e}", dir.display()))?;
        entries.sort_by_key(|e| e.file_name());
        for e in entries {
            let name = e.file_name().to_string_lossy().into_owned();
            let path = e.path();
            let inner = if prefix.is_empty() {
                name
            } else {
                format!("{prefix}/{name}")
            };
            if path.is_dir() {
                walk(&path, &inner, out)?;
            } else {
                let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
                out.push((inner, bytes));
            }
        }
        Ok(())
    }
    let dir = root.join("modelDescription").join("reference").join(id);
    if !dir
        .join("extra/org.fmi-standard.fmi-ls-ref/fmi-ls-manifest.xml")
        .is_file()
    {
        return Err(format!(
            "{} has no extra/org.fmi-standard.fmi-ls-ref/fmi-ls-manifest.xml: the reference material is committed beside the model description (python3 scripts/reference-material.py writes it)",
            dir.display()
        ));
    }
    let mut out = Vec::new();
    walk(&dir, "", &mut out)?;
    Ok(out)
}

/// Writes the archive `out` of either version: the model description, the binary at
/// `binaries/<so_path>`, the documentation page and its stylesheet, and the reference material
/// (`material`: archive path and bytes).
fn write_fmu(
    out: &Path,
    xml: &[u8],
    (so_path, so): (&str, &[u8]),
    html: &str,
    style: &[u8],
    material: &[(String, Vec<u8>)],
) -> Result<(), String> {
    let mut entries = vec![
        fmi_md::pack::Entry {
            path: "modelDescription.xml".into(),
            contents: xml,
            mode: 0o644,
        },
        fmi_md::pack::Entry {
            path: format!("binaries/{so_path}"),
            contents: so,
            mode: 0o755,
        },
        fmi_md::pack::Entry {
            path: "documentation/index.html".into(),
            contents: html.as_bytes(),
            mode: 0o644,
        },
        fmi_md::pack::Entry {
            path: "documentation/style.css".into(),
            contents: style,
            mode: 0o644,
        },
    ];
    entries.extend(material.iter().map(|(path, bytes)| fmi_md::pack::Entry {
        path: path.clone(),
        contents: bytes,
        mode: 0o644,
    }));
    fmi_md::pack::write_archive(out, &entries).map_err(|e| e.to_string())
}

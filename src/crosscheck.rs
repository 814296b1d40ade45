//! `cross-check`: the FMI Cross-Check tree of the two FMUs, `fmus/2.0/{cs,me}/linux64/
//! crane-dobc-fmu/<version>/<Model>/` with the FMU, `<Model>_in.csv`, `<Model>_ref.csv`,
//! `<Model>_ref.opt`, `ReadMe.md` and `LICENSE.txt`, as the Cross-Check rules and FMPy's
//! `fmpy.cross_check` read it.
//!
//! The convention passes no start values, so only default-parameter cases fit: the controller
//! on the recorded plant measurements of G1 (its defaults are G1's), the plant driven by a
//! recorded force and the G1 profile as `d_ext`. The CSVs are committed beside the model
//! descriptions (`modelDescription/cross-check/`, written by `scripts/reference-material.py`
//! from the Python reference) and compiled in, so the command needs nothing but the FMUs.
//! FMPy's runner steps Co-Simulation at the DefaultExperiment step doubled until at most 1000
//! steps, 32 ms here, and the references are made at that step. It simulates an FMU that offers
//! both interfaces as Co-Simulation even in `me/`, so the `me/` archive is the same FMU with
//! its `<CoSimulation>` element removed (binary and GUID unchanged).

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};

use crate::fmu::Interface;

/// The exporting tool's name in the tree.
pub const TOOL: &str = "crane-dobc-fmu";
/// The platform folder.
pub const PLATFORM: &str = "linux64";

/// The committed CSVs and options of one model and interface: (in, ref, opt).
fn material(
    model: &str,
    interface: Interface,
) -> Option<(&'static str, &'static str, &'static str)> {
    macro_rules! files {
        ($m:literal, $i:literal) => {
            (
                include_str!(concat!(
                    "../modelDescription/cross-check/",
                    $m,
                    "/",
                    $i,
                    "/",
                    $m,
                    "_in.csv"
                )),
                include_str!(concat!(
                    "../modelDescription/cross-check/",
                    $m,
                    "/",
                    $i,
                    "/",
                    $m,
                    "_ref.csv"
                )),
                include_str!(concat!(
                    "../modelDescription/cross-check/",
                    $m,
                    "/",
                    $i,
                    "/",
                    $m,
                    "_ref.opt"
                )),
            )
        };
    }
    Some(match (model, interface) {
        ("CraneController", Interface::Cs) => files!("CraneController", "cs"),
        ("CraneController", Interface::Me) => files!("CraneController", "me"),
        ("CranePlant", Interface::Cs) => files!("CranePlant", "cs"),
        ("CranePlant", Interface::Me) => files!("CranePlant", "me"),
        _ => return None,
    })
}

/// What a model's case is, for its ReadMe.
fn case_text(model: &str, interface: Interface) -> &'static str {
    match (model, interface) {
        ("CraneController", Interface::Cs) => {
            "The controller with its default parameters (the paper's G1 crane: M = 24 kg, m = 12 kg, l = 2 m, p_d = 15 m, the published exponent rule) replayed on the plant measurements x, x_dot, theta, theta_dot of the G1 closed loop (recorded at 1 ms by the project's Python reference, taken every 32 ms); the input file also gives the target p_d = 15 m, its default, as a constant column. Co-Simulation steps of 32 ms: the controller samples its inputs once per step and holds F over it (it logs once that the step differs from its sample_period of 1 ms). The reference is the project's independent Python implementation of the law replayed on the same inputs with the same steps; a value at t is the output read after the step that ends at t. Open loop, the integral of mu winds up and F grows to about 650 N by 20 s: this is the law's documented behaviour without a plant, not an error."
        }
        ("CraneController", Interface::Me) => {
            "The same controller and inputs in Model Exchange (this archive declares only the Model Exchange interface). The controller samples at its time events every sample_period = 1 ms, with the inputs interpolated linearly between the rows of the input file at those times, and F at an output point is the one computed by the sample there. The reference is the Python implementation of the law stepped at every 1 ms sample on those interpolated inputs."
        }
        ("CranePlant", _) => {
            "The plant with its default parameters (M = 24 kg, m = 12 kg, l = 2 m, no disturbance profile) driven by the force F of the G1 closed loop and by d_ext = 5 sin(0.4 pi t), the G1 disturbance, both held over each 32 ms step (written as a zero-order hold: a repeated time at every switch, the later row applying from that time on). The reference is the project's independent Python model integrated by scipy's DOP853 at rtol = atol = 1e-12 with the same held inputs."
        }
        _ => "",
    }
}

/// The ReadMe of one model folder.
fn readme(model: &str, interface: Interface, version: &str) -> String {
    let how = match interface {
        Interface::Cs => "Co-Simulation",
        Interface::Me => "Model Exchange",
    };
    format!(
        "# {model} ({how}), {TOOL} {version}\n\n{}\n\n\
         ## How it is run\n\n\
         - StartTime 0 s, StopTime 20 s, output every 32 ms (626 points), no start values.\n\
         - FMPy's cross-check runner (`python -m fmpy.cross_check --fmus_dir <tree> --simulate`) \
         steps Co-Simulation at the DefaultExperiment stepSize (1 ms) doubled until at most 1000 \
         steps, i.e. at 32 ms, the step the reference was made with; `_ref.opt` says StepSize 0.032. \
         In Model Exchange it uses StepSize as the output interval and its own solver (CVODE) \
         between the events.\n\
         - The inputs are applied at each communication point; a repeated time in \
         `{model}_in.csv` is a jump, the later row applying from that time on.\n\n\
         ## What agreement to expect\n\n\
         The FMU reproduces the reference to about 1e-12 of the signal in Co-Simulation. In Model \
         Exchange the plant's accuracy is the importer's solver's: FMPy's CVODE at its default \
         rtol 1e-5 stays within about 1e-3 of the reference, far inside the Cross-Check band.\n\n\
         The project's `crane-dobc-fmu verify` runs the FMU's own, tighter reference material \
         (FMI-LS-REF, inside each FMU under extra/org.fmi-standard.fmi-ls-ref) with stated \
         tolerances.\n",
        case_text(model, interface)
    )
}

/// The license of the exported files: the project's (MIT or Apache-2.0).
pub const LICENSE: &str = "crane-dobc-fmu is licensed under either of\n\n\
- the MIT license, below, or\n\
- the Apache License, Version 2.0 (https://www.apache.org/licenses/LICENSE-2.0)\n\n\
at your option. SPDX-License-Identifier: MIT OR Apache-2.0\n\n\
MIT License\n\n\
Copyright (c) the crane-dobc-fmu authors\n\n\
Permission is hereby granted, free of charge, to any person obtaining a copy of this software \
and associated documentation files (the \"Software\"), to deal in the Software without \
restriction, including without limitation the rights to use, copy, modify, merge, publish, \
distribute, sublicense, and/or sell copies of the Software, and to permit persons to whom the \
Software is furnished to do so, subject to the following conditions:\n\n\
The above copyright notice and this permission notice shall be included in all copies or \
substantial portions of the Software.\n\n\
THE SOFTWARE IS PROVIDED \"AS IS\", WITHOUT WARRANTY OF ANY KIND, EXPRESS OR IMPLIED, INCLUDING \
BUT NOT LIMITED TO THE WARRANTIES OF MERCHANTABILITY, FITNESS FOR A PARTICULAR PURPOSE AND \
NONINFRINGEMENT. IN NO EVENT SHALL THE AUTHORS OR COPYRIGHT HOLDERS BE LIABLE FOR ANY CLAIM, \
DAMAGES OR OTHER LIABILITY, WHETHER IN AN ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM, \
OUT OF OR IN CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE SOFTWARE.\n";

/// `xml` without its `<CoSimulation …/>` (or `<CoSimulation>…</CoSimulation>`) element.
pub fn without_co_simulation(xml: &str) -> Result<String> {
    let start = xml
        .find("<CoSimulation")
        .ok_or_else(|| anyhow!("the model description has no <CoSimulation> element"))?;
    let rest = &xml[start..];
    let open_end = rest
        .find('>')
        .ok_or_else(|| anyhow!("unterminated <CoSimulation> tag"))?;
    let end = if rest[..open_end].ends_with('/') {
        start + open_end + 1
    } else {
        let close = rest
            .find("</CoSimulation>")
            .ok_or_else(|| anyhow!("<CoSimulation> is not closed"))?;
        start + close + "</CoSimulation>".len()
    };
    // the line the element stood on goes too
    let line_start = xml[..start].rfind('\n').map_or(start, |i| i + 1);
    let before = if xml[line_start..start].trim().is_empty() {
        line_start
    } else {
        start
    };
    let after = if xml[end..].starts_with('\n') {
        end + 1
    } else {
        end
    };
    Ok(format!("{}{}", &xml[..before], &xml[after..]))
}

/// Copies the archive `from` to `to`, the model description passed through `edit`.
fn copy_archive(from: &Path, to: &Path, edit: impl Fn(&str) -> Result<String>) -> Result<()> {
    let file =
        std::fs::File::open(from).with_context(|| format!("cannot open {}", from.display()))?;
    let mut zip =
        zip::ZipArchive::new(file).map_err(|e| anyhow!("{} is not an FMU: {e}", from.display()))?;
    let out =
        std::fs::File::create(to).with_context(|| format!("cannot create {}", to.display()))?;
    let mut w = zip::ZipWriter::new(out);
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i)?;
        let name = entry.name()?.into_owned();
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes)?;
        if name == "modelDescription.xml" {
            let text = String::from_utf8(bytes)
                .map_err(|_| anyhow!("modelDescription.xml is not UTF-8"))?;
            bytes = edit(&text)?.into_bytes();
        }
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .unix_permissions(entry.unix_mode().unwrap_or(0o644))
            .last_modified_time(zip::DateTime::default());
        w.start_file(name.as_str(), options)?;
        w.write_all(&bytes)?;
    }
    w.finish()?;
    Ok(())
}

/// The folder of one model in the tree below `out`.
pub fn model_dir(out: &Path, interface: Interface, model: &str) -> PathBuf {
    out.join("fmus")
        .join("2.0")
        .join(interface.name())
        .join(PLATFORM)
        .join(TOOL)
        .join(env!("CARGO_PKG_VERSION"))
        .join(model)
}

/// Writes the tree below `out` for the FMI 2.0 archives `fmus` (model identifier, file);
/// returns the model folders written.
pub fn export(out: &Path, fmus: &[(&str, &Path)]) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for &(model, fmu) in fmus {
        if !fmu.is_file() {
            bail!(
                "{model}: {} not found (build it with `cargo build --release`)",
                fmu.display()
            );
        }
        for interface in [Interface::Cs, Interface::Me] {
            let (input, reference, opt) = material(model, interface)
                .ok_or_else(|| anyhow!("there is no Cross-Check case for {model}"))?;
            let dir = model_dir(out, interface, model);
            crate::output::create_dir(&dir)?;
            let target = dir.join(format!("{model}.fmu"));
            match interface {
                Interface::Cs => {
                    std::fs::copy(fmu, &target)
                        .with_context(|| format!("cannot copy {}", fmu.display()))?;
                }
                Interface::Me => copy_archive(fmu, &target, without_co_simulation)?,
            }
            let files = [
                (format!("{model}_in.csv"), input.to_owned()),
                (format!("{model}_ref.csv"), reference.to_owned()),
                (format!("{model}_ref.opt"), opt.to_owned()),
                (
                    "ReadMe.md".to_owned(),
                    readme(model, interface, env!("CARGO_PKG_VERSION")),
                ),
                ("LICENSE.txt".to_owned(), LICENSE.to_owned()),
            ];
            for (name, text) in files {
                let path = dir.join(&name);
                std::fs::write(&path, text)
                    .with_context(|| format!("cannot write {}", path.display()))?;
            }
            written.push(dir);
        }
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_me_description_loses_exactly_its_co_simulation_element() {
        let xml = "<a>\n  <ModelExchange x=\"1\"/>\n\n  <CoSimulation\n    y=\"2\"/>\n  <B/>\n</a>";
        assert_eq!(
            without_co_simulation(xml).unwrap(),
            "<a>\n  <ModelExchange x=\"1\"/>\n\n  <B/>\n</a>"
        );
        let nested = "<a><CoSimulation y=\"2\"><SourceFiles/></CoSimulation><B/></a>";
        assert_eq!(without_co_simulation(nested).unwrap(), "<a><B/></a>");
        assert!(without_co_simulation("<a/>").is_err());
    }

    #[test]
    fn every_model_has_both_cases_and_their_files_are_under_a_megabyte() {
        for model in ["CraneController", "CranePlant"] {
            for i in [Interface::Cs, Interface::Me] {
                let (input, reference, opt) = material(model, i).unwrap();
                assert!(
                    input.len() < 1_000_000 && reference.len() < 1_000_000,
                    "{model} {i:?}"
                );
                assert!(
                    reference.lines().next().unwrap().split(',').count() <= 11,
                    "<= 10 signals"
                );
                assert!(opt.contains("StepSize,0.032"), "{opt}");
            }
        }
    }
}

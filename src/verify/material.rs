//! Reading an FMU's reference material (FMI-LS-REF, `extra/org.fmi-standard.fmi-ls-ref/`) or a
//! user's experiments file: the manifest, the MA-HS experiments format, SSP parameter sets and
//! the CSV stimuli and references they point to.
//!
//! Relative `source`s resolve against the file that names them: the manifest's for the
//! experiments files, the experiments file's for parameters, stimuli and references.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::PathBuf;

use anyhow::{Context, Result, anyhow, bail};
use quick_xml::events::{BytesStart, Event};

use super::table::Table;

/// The folder of the layered standard in an FMU archive.
pub const LS_REF_DIR: &str = "extra/org.fmi-standard.fmi-ls-ref";
/// The manifest of the layered standard.
pub const MANIFEST: &str = "extra/org.fmi-standard.fmi-ls-ref/fmi-ls-manifest.xml";
/// The layered standard's name, as its manifest must give it.
pub const LS_NAME: &str = "org.fmi-standard.fmi-ls-ref";
/// The MIME type of an experiments file (MA-HS-Experiments).
pub const EXPERIMENTS_TYPE: &str = "application/x-ma-hs-experiments";
/// The MIME type of an SSP parameter set.
pub const SSV_TYPE: &str = "application/x-ssp-parameter-set";
/// The annotation type under which the stated tolerances of a reference are written.
pub const TOLERANCES_ANNOTATION: &str = "org.crane-dobc-fmu.tolerances";

/// Where material is read from: files inside an FMU archive, or files on disk.
pub enum Source {
    /// Paths inside this archive.
    Archive(PathBuf),
    /// Paths on disk.
    Disk,
}

impl Source {
    /// The bytes of `path` (an archive path with `/`, or a file path).
    pub fn read(&self, path: &str) -> Result<Vec<u8>> {
        match self {
            Source::Archive(fmu) => {
                let file = std::fs::File::open(fmu)
                    .with_context(|| format!("cannot open {}", fmu.display()))?;
                let mut zip = zip::ZipArchive::new(file)
                    .map_err(|e| anyhow!("{} is not an FMU archive: {e}", fmu.display()))?;
                let mut entry = zip.by_name(path).map_err(|_| {
                    anyhow!(
                        "{} has no {path} (named by its reference material)",
                        fmu.display()
                    )
                })?;
                let mut out = Vec::new();
                entry.read_to_end(&mut out)?;
                Ok(out)
            }
            Source::Disk => std::fs::read(path).with_context(|| format!("cannot read {path}")),
        }
    }

    fn text(&self, path: &str) -> Result<String> {
        String::from_utf8(self.read(path)?).map_err(|_| anyhow!("{path} is not UTF-8 text"))
    }
}

/// `source` resolved against the folder of `base` (`..` and `.` removed; archive paths stay
/// relative to the archive's root, so one cannot leave it).
pub fn resolve(base: &str, source: &str) -> Result<String> {
    if source.contains("://") || source.starts_with('/') {
        bail!(
            "`{source}` is not a relative URI: only files inside the FMU (or beside the experiments file) are read"
        );
    }
    let folder = match base.rfind('/') {
        Some(i) => &base[..i],
        None => "",
    };
    let mut parts: Vec<&str> = folder.split('/').filter(|p| !p.is_empty()).collect();
    let absolute = base.starts_with('/');
    for p in source.split('/') {
        match p {
            "" | "." => {}
            ".." => {
                if parts.pop().is_none() {
                    bail!("`{source}` leaves the folder it is relative to ({base})");
                }
            }
            p => parts.push(p),
        }
    }
    let joined = parts.join("/");
    Ok(if absolute {
        format!("/{joined}")
    } else {
        joined
    })
}

/// An XML element: its name without prefix, its attributes and its children.
#[derive(Clone, Debug, Default)]
pub struct Element {
    /// The local name.
    pub name: String,
    /// Attributes by their qualified name as written (`fmi-ls:fmi-ls-name`).
    pub attributes: Vec<(String, String)>,
    /// Child elements in order.
    pub children: Vec<Element>,
}

impl Element {
    /// The attribute whose local name is `name`.
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attributes
            .iter()
            .find(|(k, _)| k == name || k.rsplit(':').next() == Some(name))
            .map(|(_, v)| v.as_str())
    }

    /// The children called `name`.
    pub fn all<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Element> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }

    /// The first child called `name`.
    pub fn first(&self, name: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == name)
    }
}

fn start(e: &BytesStart<'_>) -> Result<Element> {
    let local = e.local_name();
    let name = String::from(local.as_ref());
    let mut attributes = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|e| anyhow!("malformed attribute: {e}"))?;
        let key = String::from(a.key.as_ref());
        let value = a
            .normalized_value(quick_xml::XmlVersion::Implicit1_0)
            .map_err(|e| anyhow!("attribute {key}: {e}"))?;
        attributes.push((key, value.into_owned()));
    }
    Ok(Element {
        name,
        attributes,
        children: Vec::new(),
    })
}

/// Parses an XML document into its root element.
pub fn parse_xml(text: &str, what: &str) -> Result<Element> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut stack: Vec<Element> = Vec::new();
    loop {
        let event = reader
            .read_event()
            .map_err(|e| anyhow!("{what} is not well-formed XML: {e}"))?;
        match event {
            Event::Start(e) => stack.push(start(&e).with_context(|| what.to_owned())?),
            Event::Empty(e) => {
                let el = start(&e).with_context(|| what.to_owned())?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(el),
                    None => return Ok(el),
                }
            }
            Event::End(_) => {
                let el = stack
                    .pop()
                    .ok_or_else(|| anyhow!("{what}: unbalanced end tag"))?;
                match stack.last_mut() {
                    Some(parent) => parent.children.push(el),
                    None => return Ok(el),
                }
            }
            Event::Eof => bail!("{what} has no root element"),
            _ => {}
        }
    }
}

/// One entry of the manifest.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Related {
    /// MIME type (default `application/octet-stream`).
    pub mime: String,
    /// The resolved archive path.
    pub path: String,
    /// The role, e.g. `experiment/validation`.
    pub role: String,
}

/// The manifest's entries; its root must be an FMI-LS-REF `fmiReferences`.
pub fn manifest(source: &Source) -> Result<Vec<Related>> {
    if let Source::Archive(fmu) = source {
        let file =
            std::fs::File::open(fmu).with_context(|| format!("cannot open {}", fmu.display()))?;
        zip::ZipArchive::new(file)
            .map_err(|e| anyhow!("{} is not an FMU archive (a zip file): {e}", fmu.display()))?;
    }
    let text = source.text(MANIFEST).map_err(|_| {
        anyhow!("the FMU has no reference material: no {MANIFEST} (give an experiments file with --experiments)")
    })?;
    let root = parse_xml(&text, MANIFEST)?;
    if root.name != "fmiReferences" {
        bail!(
            "{MANIFEST}: the root element is <{}>, not <fmiReferences>",
            root.name
        );
    }
    if root.attr("fmi-ls-name") != Some(LS_NAME) {
        bail!(
            "{MANIFEST}: fmi-ls-name is {:?}, not {LS_NAME:?}",
            root.attr("fmi-ls-name")
        );
    }
    root.all("Related")
        .map(|r| {
            let source_attr = r
                .attr("source")
                .ok_or_else(|| anyhow!("{MANIFEST}: a <Related> has no source"))?;
            Ok(Related {
                mime: r
                    .attr("type")
                    .unwrap_or("application/octet-stream")
                    .to_owned(),
                path: resolve(MANIFEST, source_attr)?,
                role: r.attr("role").unwrap_or("").to_owned(),
            })
        })
        .collect()
}

/// The experiments files the manifest lists (role `experiment`, any sub-role).
pub fn experiments_files(source: &Source) -> Result<Vec<String>> {
    let files: Vec<String> = manifest(source)?
        .into_iter()
        .filter(|r| r.role == "experiment" || r.role.starts_with("experiment/"))
        .map(|r| {
            if r.mime == EXPERIMENTS_TYPE {
                Ok(r.path)
            } else {
                Err(anyhow!(
                    "{}: experiments of type {} cannot be run (only {EXPERIMENTS_TYPE})",
                    r.path,
                    r.mime
                ))
            }
        })
        .collect::<Result<_>>()?;
    if files.is_empty() {
        bail!("{MANIFEST} lists no experiments file (role experiment)");
    }
    Ok(files)
}

/// A parameter value of a parameter set, typed as the set writes it.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterValue {
    /// The variable name.
    pub name: String,
    /// The value as written (`16.0`, `3`, `true`).
    pub text: String,
}

/// One experiment of an experiments file.
#[derive(Clone, Debug)]
pub struct Experiment {
    /// Its name (the case name in reports).
    pub name: String,
    /// Its description.
    pub description: String,
    /// Start, stop and step of the transient simulation.
    pub start: f64,
    /// Stop time.
    pub stop: f64,
    /// Communication step (Co-Simulation) and output interval (Model Exchange).
    pub step: f64,
    /// The solver tolerance, if the experiment gives one.
    pub tolerance: Option<f64>,
    /// Its parameter set, in file order.
    pub parameters: Vec<ParameterValue>,
    /// Its stimuli.
    pub stimuli: Option<Table>,
    /// Its reference.
    pub references: Table,
    /// Stated absolute tolerance per reference signal.
    pub tolerances: BTreeMap<String, f64>,
    /// Where the experiment came from, for messages.
    pub file: String,
}

fn number(e: &Element, attr: &str, what: &str) -> Result<Option<f64>> {
    e.attr(attr)
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| anyhow!("{what}: {attr}=\"{v}\" is not a finite number"))
        })
        .transpose()
}

/// The experiments of the MA-HS experiments file at `path`.
pub fn experiments(source: &Source, path: &str) -> Result<Vec<Experiment>> {
    let text = source.text(path)?;
    let root = parse_xml(&text, path)?;
    if root.name != "Experiments" {
        bail!(
            "{path}: the root element is <{}>, not <Experiments>",
            root.name
        );
    }
    let mut out = Vec::new();
    for e in root.all("Experiment") {
        let name = e
            .attr("name")
            .ok_or_else(|| anyhow!("{path}: an <Experiment> has no name"))?
            .to_owned();
        let what = format!("{path}, experiment {name}");
        let analysis = e
            .children
            .iter()
            .find(|c| {
                !matches!(
                    c.name.as_str(),
                    "Parameters" | "Stimuli" | "References" | "Annotations"
                )
            })
            .ok_or_else(|| anyhow!("{what}: no analysis type (TransientSimulation)"))?;
        if analysis.name != "TransientSimulation" {
            bail!(
                "{what}: the analysis type is {}; only TransientSimulation experiments can be run",
                analysis.name
            );
        }
        let start = number(analysis, "startTime", &what)?.unwrap_or(0.0);
        let stop = number(analysis, "stopTime", &what)?
            .ok_or_else(|| anyhow!("{what}: TransientSimulation has no stopTime"))?;
        let step = number(analysis, "stepSize", &what)?
            .ok_or_else(|| anyhow!("{what}: TransientSimulation has no stepSize"))?;
        if stop <= start || step <= 0.0 || step > stop - start {
            bail!(
                "{what}: needs startTime < stopTime and 0 < stepSize <= stopTime - startTime (got {start}, {stop}, {step})"
            );
        }
        let typed = |el: &Element, default: &str, allowed: &str| -> Result<String> {
            let mime = el.attr("type").unwrap_or(default);
            if mime != allowed {
                bail!(
                    "{what}: <{}> of type {mime} cannot be read (only {allowed})",
                    el.name
                );
            }
            resolve(
                path,
                el.attr("source")
                    .ok_or_else(|| anyhow!("{what}: <{}> has no source", el.name))?,
            )
        };
        let parameters = match e.first("Parameters") {
            Some(p) => parameter_set(source, &typed(p, SSV_TYPE, SSV_TYPE)?)?,
            None => Vec::new(),
        };
        let stimuli = match e.first("Stimuli") {
            Some(s) => {
                let file = typed(s, "text/csv", "text/csv")?;
                Some(Table::parse(&source.text(&file)?, &file)?)
            }
            None => None,
        };
        let r = e.first("References").ok_or_else(|| {
            anyhow!("{what}: no <References>: there is nothing to verify against")
        })?;
        let file = typed(r, "text/csv", "text/csv")?;
        let references = Table::parse(&source.text(&file)?, &file)?;
        let mut tolerances = BTreeMap::new();
        for a in r.all("Annotations").flat_map(|a| a.all("Annotation")) {
            if a.attr("type") != Some(TOLERANCES_ANNOTATION) {
                continue;
            }
            for t in a.all("Tolerance") {
                let var = t
                    .attr("variable")
                    .ok_or_else(|| anyhow!("{what}: a <Tolerance> has no variable"))?;
                let abs = number(t, "absolute", &what)?
                    .filter(|v| *v > 0.0)
                    .ok_or_else(|| anyhow!("{what}: the tolerance of {var} needs absolute > 0"))?;
                if references.column(var).is_none() {
                    bail!("{what}: a tolerance is stated for {var}, which {file} does not have");
                }
                tolerances.insert(var.to_owned(), abs);
            }
        }
        out.push(Experiment {
            description: e.attr("description").unwrap_or("").to_owned(),
            tolerance: number(e, "tolerance", &what)?,
            name,
            start,
            stop,
            step,
            parameters,
            stimuli,
            references,
            tolerances,
            file: path.to_owned(),
        });
    }
    if out.is_empty() {
        bail!("{path} has no <Experiment>");
    }
    Ok(out)
}

/// The parameters of an SSP parameter set (SSV): name and value of each.
pub fn parameter_set(source: &Source, path: &str) -> Result<Vec<ParameterValue>> {
    let root = parse_xml(&source.text(path)?, path)?;
    if root.name != "ParameterSet" {
        bail!(
            "{path}: the root element is <{}>, not <ssv:ParameterSet>",
            root.name
        );
    }
    let mut out = Vec::new();
    for p in root.all("Parameters").flat_map(|p| p.all("Parameter")) {
        let name = p
            .attr("name")
            .ok_or_else(|| anyhow!("{path}: a parameter has no name"))?;
        let value = p
            .children
            .iter()
            .find(|c| {
                matches!(
                    c.name.as_str(),
                    "Real" | "Integer" | "Boolean" | "Enumeration"
                )
            })
            .ok_or_else(|| {
                anyhow!(
                    "{path}: parameter {name} has no Real, Integer, Boolean or Enumeration value"
                )
            })?;
        let text = value
            .attr("value")
            .ok_or_else(|| anyhow!("{path}: parameter {name} has no value"))?;
        out.push(ParameterValue {
            name: name.to_owned(),
            text: text.to_owned(),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_resolve_against_the_naming_file() {
        assert_eq!(
            resolve(MANIFEST, "validation.exp").unwrap(),
            format!("{LS_REF_DIR}/validation.exp")
        );
        assert_eq!(
            resolve(MANIFEST, "../../documentation/fmi-ls-ref.html").unwrap(),
            "documentation/fmi-ls-ref.html"
        );
        assert_eq!(
            resolve("/tmp/x/exp.xml", "./a.csv").unwrap(),
            "/tmp/x/a.csv"
        );
        assert!(resolve(MANIFEST, "../../../x").is_err());
        assert!(resolve(MANIFEST, "https://example.com/x.csv").is_err());
    }

    #[test]
    fn xml_is_read_with_prefixes_dropped_from_names() {
        let root = parse_xml(
            r#"<?xml version="1.0"?><ssv:ParameterSet xmlns:ssv="u" name="n"><ssv:Parameters><ssv:Parameter name="m"><ssv:Real value="16.0"/></ssv:Parameter></ssv:Parameters></ssv:ParameterSet>"#,
            "p.ssv",
        )
        .unwrap();
        assert_eq!(root.name, "ParameterSet");
        let p = root
            .first("Parameters")
            .unwrap()
            .first("Parameter")
            .unwrap();
        assert_eq!(
            (p.attr("name"), p.children[0].attr("value")),
            (Some("m"), Some("16.0"))
        );
        assert!(parse_xml("<a><b></a>", "bad.xml").is_err());
    }
}

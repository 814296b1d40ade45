//! Writes the `.fmu` archive: a zip with forward-slash paths, deflate or store only, no
//! symlinks, `modelDescription.xml` at the root and the library under `binaries/linux64/`.
//! The same writer packs the `.ssp` archives of [`crate::ssp`] (any file name works: the
//! temporary file is `<name>.partial` beside it).

use std::io::Write;
use std::path::Path;

use zip::CompressionMethod;
use zip::write::SimpleFileOptions;

/// One file of the archive.
pub struct Entry<'a> {
    /// Path inside the archive, with forward slashes.
    pub path: String,
    pub contents: &'a [u8],
    /// Unix permission bits, e.g. 0o755 for the shared library.
    pub mode: u32,
}

/// Packs the entries into `out`, replacing it atomically so that a failed build never leaves a
/// half-written archive that an importer would then load.
pub fn write_archive(out: &Path, entries: &[Entry<'_>]) -> Result<(), crate::Error> {
    let err = |what: &str, e: &dyn std::fmt::Display| {
        crate::Error(format!("{}: {what}: {e}", out.display()))
    };
    for e in entries {
        if e.path.contains('\\') || e.path.starts_with('/') || e.path.split('/').any(|p| p == "..")
        {
            return Err(crate::Error(format!(
                "archive path {:?} is not a relative forward-slash path",
                e.path
            )));
        }
    }
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| err("cannot create folder", &e))?;
    }
    // `<file name>.partial` (e.g. X.fmu.partial, X.ssp.partial) in the same folder
    let mut tmp_name = out
        .file_name()
        .ok_or_else(|| crate::Error(format!("{}: not a file path", out.display())))?
        .to_os_string();
    tmp_name.push(".partial");
    let tmp = out.with_file_name(tmp_name);
    let file = std::fs::File::create(&tmp).map_err(|e| err("cannot create", &e))?;
    let mut zip = zip::ZipWriter::new(file);
    for e in entries {
        let options = SimpleFileOptions::default()
            .compression_method(CompressionMethod::Deflated)
            .unix_permissions(e.mode)
            .last_modified_time(zip::DateTime::default());
        zip.start_file(e.path.as_str(), options)
            .map_err(|x| err("cannot add entry", &x))?;
        zip.write_all(e.contents)
            .map_err(|x| err("cannot write entry", &x))?;
    }
    zip.finish().map_err(|e| err("cannot finish", &e))?;
    std::fs::rename(&tmp, out).map_err(|e| err("cannot move into place", &e))?;
    Ok(())
}

//! Output files that are complete or absent: checked before a run starts, written to a
//! temporary sibling, then renamed. Also stdout writing that treats a closed pipe as the
//! reader's choice, not an error.

use std::io::Write;
use std::path::Path;

use anyhow::Context;

use crate::Failure;

/// An output a command was asked to write: its flag, path and the extension its format needs.
pub struct Output<'a> {
    /// The flag, e.g. `--png`.
    pub flag: &'static str,
    /// The path given.
    pub path: &'a Path,
    /// The extension the format is written with, e.g. `png`.
    pub ext: &'static str,
}

/// Checks every output before any work: each path's extension names its format (exit 2),
/// and each can be created in its folder (exit 1, as any output that cannot be written).
/// Every format has its own extension and flag, so no path can be given to two flags.
pub fn check_outputs(outputs: &[Output<'_>]) -> Result<(), Failure> {
    for o in outputs {
        check_extension(o.flag, o.path, o.ext)?;
        check_writable(o.path)?;
    }
    Ok(())
}

/// That `path`, given to `flag`, ends in `.ext` (exit 2).
pub fn check_extension(flag: &str, path: &Path, ext: &str) -> Result<(), Failure> {
    let has = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if has.eq_ignore_ascii_case(ext) {
        return Ok(());
    }
    Err(Failure::Input(format!("{flag} {}: writes {} data; name the file *.{ext}", path.display(), ext.to_uppercase())))
}

/// Fails before the first run, not after the last, when `out` cannot be created (exit 1,
/// like any output file that cannot be written).
pub fn check_writable(out: &Path) -> Result<(), Failure> {
    let cannot = |why: String| Err(Failure::Other(anyhow::anyhow!("{}: cannot write: {why}", out.display())));
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = match out.file_name() {
        Some(n) if !out.is_dir() => n.to_string_lossy().into_owned(),
        _ => return cannot("it is a folder, not a file name".into()),
    };
    if !dir.is_dir() {
        return cannot(format!("the folder {} does not exist", dir.display()));
    }
    let probe = dir.join(format!(".{name}.probe-{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => cannot(e.to_string()),
    }
}

/// Writes `path` atomically with `fill`, which gets a buffered writer.
pub fn write_atomic(path: &Path, fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> anyhow::Result<()> {
    let name = path.file_name().with_context(|| format!("{}: not a file name", path.display()))?;
    let tmp = path.with_file_name(format!(".{}.partial-{}", name.to_string_lossy(), std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        fill(&mut w)?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.with_context(|| format!("{}: cannot write", path.display()))
}

/// Prints to stdout; a broken pipe (`| head`) ends printing quietly.
pub fn print(text: &str) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes()).and_then(|()| out.flush());
}

//! A look at an FMU's shared library before `dlopen` maps it: a truncated `.so` (an interrupted
//! copy or download inside an otherwise valid zip) passes the loader's first checks and then
//! kills the process with SIGBUS when the loader touches a mapped page past the end of the file.
//! So the header, the program and section header tables and every loadable segment must lie
//! inside the file, and the file must be a shared library for this machine. Pure parsing of the
//! header bytes (the ELF-64 layout of the System V gABI), no loader involved.

use std::fmt;
use std::io::Read;
use std::path::Path;

/// Size of the ELF-64 file header.
const EHDR_SIZE: u64 = 64;
/// Size of an ELF-64 program header entry.
const PHDR_SIZE: u64 = 56;
/// Size of an ELF-64 section header entry.
const SHDR_SIZE: u64 = 64;
/// `e_type` of a shared object.
const ET_DYN: u16 = 3;
/// `p_type` of a loadable segment.
const PT_LOAD: u32 = 1;

/// `e_machine` of this process's architecture (what `dlopen` can load).
const fn host_machine() -> (u16, &'static str) {
    if cfg!(target_arch = "x86_64") {
        (62, "x86-64")
    } else if cfg!(target_arch = "aarch64") {
        (183, "AArch64")
    } else if cfg!(target_arch = "riscv64") {
        (243, "RISC-V")
    } else {
        (0, "this machine")
    }
}

fn machine_name(m: u16) -> String {
    match m {
        3 => "x86 (32-bit)".into(),
        40 => "ARM (32-bit)".into(),
        62 => "x86-64".into(),
        183 => "AArch64".into(),
        243 => "RISC-V".into(),
        _ => format!("machine {m}"),
    }
}

/// Why a file cannot be loaded as this machine's shared library.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ElfError(pub String);

impl fmt::Display for ElfError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ElfError {}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"))
}

/// `offset + count · size`, the end of a table, or None if it overflows.
fn table_end(offset: u64, count: u64, size: u64) -> Option<u64> {
    count.checked_mul(size)?.checked_add(offset)
}

fn truncated(what: &str, end: Option<u64>, len: u64) -> ElfError {
    ElfError(match end {
        Some(end) => format!(
            "truncated: {what} ends at byte {end}, but the file has only {len} bytes (an \
             interrupted copy or download?)"
        ),
        None => format!("damaged: {what} lies beyond any possible file size"),
    })
}

/// Checks `bytes`, the whole content of a shared library: ELF magic, 64-bit, little-endian,
/// this machine, a shared object (`ET_DYN`), and the program header table, every loadable
/// segment and the section header table within the file's length (in that order, so a cut
/// is named by the first part it hits).
pub fn check(bytes: &[u8]) -> Result<(), ElfError> {
    let len = bytes.len() as u64;
    if bytes.len() < 4 || bytes[..4] != *b"\x7fELF" {
        return Err(ElfError(format!(
            "not an ELF shared library (it starts with {:?}, not the ELF magic \\x7fELF)",
            String::from_utf8_lossy(&bytes[..bytes.len().min(8)])
        )));
    }
    if len < EHDR_SIZE {
        return Err(truncated("the ELF header", Some(EHDR_SIZE), len));
    }
    match bytes[4] {
        2 => {}
        1 => {
            return Err(ElfError(
                "a 32-bit ELF file: this 64-bit process cannot load it".into(),
            ));
        }
        c => return Err(ElfError(format!("an ELF file of unknown class {c}"))),
    }
    if bytes[5] != 1 {
        return Err(ElfError(
            "a big-endian ELF file: this machine is little-endian".into(),
        ));
    }
    let e_type = u16_at(bytes, 16);
    if e_type != ET_DYN {
        return Err(ElfError(format!(
            "an ELF file of type {} ({}), not a shared library (type 3)",
            e_type,
            match e_type {
                1 => "a relocatable object",
                2 => "an executable",
                4 => "a core dump",
                _ => "unknown",
            }
        )));
    }
    let (host, host_name) = host_machine();
    let machine = u16_at(bytes, 18);
    if machine != host {
        return Err(ElfError(format!(
            "a shared library for {}, this process runs on {host_name}",
            machine_name(machine)
        )));
    }
    let (phoff, shoff) = (u64_at(bytes, 32), u64_at(bytes, 40));
    let (phentsize, phnum) = (u64::from(u16_at(bytes, 54)), u64::from(u16_at(bytes, 56)));
    let (shentsize, shnum) = (u64::from(u16_at(bytes, 58)), u64::from(u16_at(bytes, 60)));
    if phnum > 0 && phentsize < PHDR_SIZE {
        return Err(ElfError(format!(
            "damaged: program header entries of {phentsize} bytes (ELF-64 has {PHDR_SIZE})"
        )));
    }
    let ph_end = table_end(phoff, phnum, phentsize);
    if ph_end.is_none_or(|e| e > len) {
        return Err(truncated(
            &format!("its program header table ({phnum} entries from byte {phoff})"),
            ph_end,
            len,
        ));
    }
    for i in 0..phnum {
        // In range: the table's end was checked against the length above.
        let at = (phoff + i * phentsize) as usize;
        if u32_at(bytes, at) != PT_LOAD {
            continue;
        }
        let (offset, filesz) = (u64_at(bytes, at + 8), u64_at(bytes, at + 32));
        let end = offset.checked_add(filesz);
        if end.is_none_or(|e| e > len) {
            return Err(truncated(
                &format!("its loadable segment {i} ({filesz} bytes from byte {offset})"),
                end,
                len,
            ));
        }
    }
    if shoff != 0 && shnum > 0 {
        if shentsize < SHDR_SIZE {
            return Err(ElfError(format!(
                "damaged: section header entries of {shentsize} bytes (ELF-64 has {SHDR_SIZE})"
            )));
        }
        let sh_end = table_end(shoff, shnum, shentsize);
        if sh_end.is_none_or(|e| e > len) {
            return Err(truncated(
                &format!("its section header table ({shnum} entries from byte {shoff})"),
                sh_end,
                len,
            ));
        }
    }
    Ok(())
}

/// Checks the shared library at `path` (see [`check`]).
pub fn check_file(path: &Path) -> Result<(), ElfError> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(|e| ElfError(format!("unreadable ({e})")))?;
    check(&bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal ELF-64 shared object of this machine: the header, two program headers (a
    /// PT_LOAD of `seg` bytes at 0x200 and a PT_DYNAMIC), one section header at the end.
    fn elf(seg: u64) -> Vec<u8> {
        let mut b = vec![0u8; 0x200 + seg as usize + 64];
        b[..4].copy_from_slice(b"\x7fELF");
        b[4] = 2;
        b[5] = 1;
        b[6] = 1;
        b[16..18].copy_from_slice(&ET_DYN.to_le_bytes());
        b[18..20].copy_from_slice(&host_machine().0.to_le_bytes());
        b[32..40].copy_from_slice(&64u64.to_le_bytes());
        let shoff = 0x200 + seg;
        b[40..48].copy_from_slice(&shoff.to_le_bytes());
        b[54..56].copy_from_slice(&56u16.to_le_bytes());
        b[56..58].copy_from_slice(&2u16.to_le_bytes());
        b[58..60].copy_from_slice(&64u16.to_le_bytes());
        b[60..62].copy_from_slice(&1u16.to_le_bytes());
        // PT_LOAD
        b[64..68].copy_from_slice(&PT_LOAD.to_le_bytes());
        b[64 + 8..64 + 16].copy_from_slice(&0x200u64.to_le_bytes());
        b[64 + 32..64 + 40].copy_from_slice(&seg.to_le_bytes());
        // PT_DYNAMIC, whose extent is not a loadable segment's
        b[120..124].copy_from_slice(&2u32.to_le_bytes());
        b
    }

    #[test]
    fn a_whole_library_passes_and_every_cut_is_named() {
        let whole = elf(1000);
        assert_eq!(check(&whole), Ok(()));
        let cut = |n: usize| check(&whole[..n]).unwrap_err().0;
        assert!(
            cut(40).contains("the ELF header ends at byte 64"),
            "{}",
            cut(40)
        );
        assert!(cut(64).contains("program header table (2 entries from byte 64) ends at byte 176"));
        assert!(cut(150).contains("program header table"));
        // inside the segment, and one byte short of its end
        assert!(cut(0x200 + 10).contains("loadable segment 0 (1000 bytes from byte 512)"));
        assert!(cut(0x200 + 999).contains("ends at byte 1512, but the file has only 1511 bytes"));
        // the section headers, last in the file
        assert!(cut(whole.len() - 1).contains("section header table (1 entries from byte 1512)"));
    }

    #[test]
    fn other_files_are_named_for_what_they_are() {
        let mut b = elf(100);
        b[18..20]
            .copy_from_slice(&(if host_machine().0 == 183 { 62u16 } else { 183 }).to_le_bytes());
        assert!(check(&b).unwrap_err().0.contains("a shared library for"));
        let mut b = elf(100);
        b[4] = 1;
        assert!(check(&b).unwrap_err().0.contains("32-bit"));
        let mut b = elf(100);
        b[5] = 2;
        assert!(check(&b).unwrap_err().0.contains("big-endian"));
        let mut b = elf(100);
        b[16] = 2;
        assert!(check(&b).unwrap_err().0.contains("an executable"));
        assert!(
            check(b"#!/bin/sh\n")
                .unwrap_err()
                .0
                .contains("not an ELF shared library")
        );
        assert!(check(b"").unwrap_err().0.contains("not an ELF"));
        // a segment whose end overflows
        let mut b = elf(100);
        b[64 + 32..64 + 40].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(
            check(&b)
                .unwrap_err()
                .0
                .contains("beyond any possible file size")
        );
    }
}

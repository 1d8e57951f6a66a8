//! A check of an ELF shared library's headers against the file before it
//! is opened: `dlopen` maps a truncated library and the process dies of
//! SIGBUS at the first touch past its end, so a library whose headers
//! promise more bytes than the file holds is refused here instead.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

/// `\x7fELF`.
const MAGIC: [u8; 4] = [0x7f, b'E', b'L', b'F'];

/// The section type of sections with no bytes in the file (`.bss`).
const SHT_NOBITS: u32 = 8;

/// Reads little- or big-endian integers of an ELF file.
struct Reader<'a> {
    bytes: &'a [u8],
    big_endian: bool,
}

impl Reader<'_> {
    fn uint(&self, at: usize, size: usize) -> Option<u64> {
        let field = self.bytes.get(at..at.checked_add(size)?)?;
        let mut value = 0u64;
        for k in 0..size {
            let byte = if self.big_endian {
                field[k]
            } else {
                field[size - 1 - k]
            };
            value = (value << 8) | u64::from(byte);
        }
        Some(value)
    }
}

/// Reads `len` bytes of `file` from `offset` (within the file: checked
/// before).
fn read_at(file: &mut File, offset: u64, len: u64) -> std::io::Result<Vec<u8>> {
    let mut bytes = vec![0; len as usize];
    file.seek(SeekFrom::Start(offset))?;
    file.read_exact(&mut bytes)?;
    Ok(bytes)
}

/// Refuses an ELF file whose header, program headers, segments, section
/// headers or sections reach past its end. Files that are not ELF (another
/// platform's libraries) pass: the loader says what they are. Reads the
/// header and the two header tables only, not the whole library.
pub fn check_extents(path: &Path) -> Result<(), String> {
    let unreadable = |e: std::io::Error| format!("cannot be read: {e}");
    let mut file = File::open(path).map_err(unreadable)?;
    let len = file.metadata().map_err(unreadable)?.len();
    let mut head = Vec::with_capacity(64);
    (&mut file)
        .take(64)
        .read_to_end(&mut head)
        .map_err(unreadable)?;
    if head.get(..4) != Some(&MAGIC[..]) {
        return Ok(());
    }
    let truncated = |what: &str, end: u64| {
        format!(
            "is truncated or corrupt: its ELF {what} ends at byte {end}, but the file has {len} bytes"
        )
    };
    let wide = match head.get(4) {
        Some(1) => false,
        Some(2) => true,
        _ => return Err("is corrupt: its ELF class is neither 32- nor 64-bit".to_owned()),
    };
    let big_endian = head.get(5) == Some(&2);
    let r = Reader {
        bytes: &head,
        big_endian,
    };
    let word = if wide { 8 } else { 4 };
    let header_size = if wide { 64 } else { 52 };
    let field = |at: usize, size: usize| {
        r.uint(at, size)
            .ok_or_else(|| truncated("header", header_size))
    };
    // e_phoff, e_shoff, then e_phentsize, e_phnum, e_shentsize, e_shnum.
    let ph_offset = field(24 + word, word)?;
    let sh_offset = field(24 + 2 * word, word)?;
    let tail = 24 + 3 * word + 4 + 2;
    let (ph_size, ph_count) = (field(tail, 2)?, field(tail + 2, 2)?);
    let (sh_size, sh_count) = (field(tail + 4, 2)?, field(tail + 6, 2)?);
    // Each table entry's (offset, size) fields, and the one to skip: a
    // segment's p_offset and p_filesz; a section's sh_offset and sh_size,
    // none for NOBITS sections (.bss has no bytes in the file).
    let tables = [
        (
            "program headers",
            "segment",
            ph_offset,
            ph_size,
            ph_count,
            if wide { (8, 32) } else { (4, 16) },
            false,
        ),
        (
            "section headers",
            "section",
            sh_offset,
            sh_size,
            sh_count,
            if wide { (24, 32) } else { (16, 20) },
            true,
        ),
    ];
    for (table, entry, offset, size, count, (at_offset, at_size), skip_nobits) in tables {
        let end = offset.saturating_add(size * count);
        if end > len {
            return Err(truncated(table, end));
        }
        let bytes = read_at(&mut file, offset, size * count).map_err(unreadable)?;
        let r = Reader {
            bytes: &bytes,
            big_endian,
        };
        for k in 0..count {
            let at = (k * size) as usize;
            if skip_nobits && r.uint(at + 4, 4) == Some(u64::from(SHT_NOBITS)) {
                continue;
            }
            let start = r.uint(at + at_offset, word).unwrap_or(0);
            let end = start.saturating_add(r.uint(at + at_size, word).unwrap_or(0));
            if end > len {
                return Err(truncated(entry, end));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_whole_elf_file_passes_and_a_truncated_one_is_refused() {
        // The test binary itself is an ELF file on Linux.
        let exe = std::env::current_exe().unwrap();
        if std::fs::read(&exe).unwrap().get(..4) != Some(&MAGIC[..]) {
            return;
        }
        assert_eq!(check_extents(&exe), Ok(()));
        let bytes = std::fs::read(&exe).unwrap();
        let dir = std::env::temp_dir().join(format!("gantry-elf-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for keep in [bytes.len() / 2, 40, bytes.len() - 1] {
            let cut = dir.join("cut.so");
            std::fs::write(&cut, &bytes[..keep]).unwrap();
            let refused = check_extents(&cut).unwrap_err();
            assert!(refused.contains("truncated"), "{keep} bytes: {refused}");
        }
        let not_elf = dir.join("text.so");
        std::fs::write(&not_elf, b"hello").unwrap();
        assert_eq!(check_extents(&not_elf), Ok(()));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

//! A zip archive of stored (uncompressed) files, as Blender's add-on installer and
//! Python's `zipfile` read it: local headers, the central directory and its end
//! record (PKWARE APPNOTE 4.3), CRC-32 per file, no compression, no zip64. Every
//! time stamp is 1980-01-01 00:00, so the same files give the same bytes.

/// Largest archive written: the offsets are 32-bit and no zip64 record is written.
const MAX_BYTES: usize = u32::MAX as usize;
/// MS-DOS date of 1980-01-01: (year - 1980) << 9 | month << 5 | day.
const DOS_DATE: u16 = 1 << 5 | 1;

/// The CRC-32 of zip (and PNG): reflected polynomial 0xEDB88320, initial and final
/// value 0xFFFFFFFF.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = u32::MAX;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

/// The archive of `files` (path inside the archive with `/` separators, contents),
/// or `None` when it would pass 4 GiB or hold more than 65535 files.
pub fn stored(files: &[(&str, &[u8])]) -> Option<Vec<u8>> {
    let total: usize = files.iter().map(|(n, d)| 76 + 2 * n.len() + d.len()).sum::<usize>() + 22;
    if total > MAX_BYTES || files.len() > usize::from(u16::MAX) {
        return None;
    }
    let mut out = Vec::with_capacity(total);
    let mut central = Vec::new();
    for (name, data) in files {
        let offset = out.len() as u32;
        // version needed 2.0, flags 0 (bit 11 would mark UTF-8 names), method 0 (stored)
        let common = |v: &mut Vec<u8>| {
            v.extend_from_slice(&20u16.to_le_bytes());
            v.extend_from_slice(&0u16.to_le_bytes());
            v.extend_from_slice(&0u16.to_le_bytes());
            v.extend_from_slice(&0u16.to_le_bytes());
            v.extend_from_slice(&DOS_DATE.to_le_bytes());
            v.extend_from_slice(&crc32(data).to_le_bytes());
            v.extend_from_slice(&(data.len() as u32).to_le_bytes());
            v.extend_from_slice(&(data.len() as u32).to_le_bytes());
            v.extend_from_slice(&(name.len() as u16).to_le_bytes());
            v.extend_from_slice(&0u16.to_le_bytes());
        };
        out.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
        common(&mut out);
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(data);
        central.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
        central.extend_from_slice(&20u16.to_le_bytes()); // made by: MS-DOS, 2.0
        common(&mut central);
        // comment length, disk number, internal (2 bytes each) and external attributes
        central.extend_from_slice(&[0; 10]);
        central.extend_from_slice(&offset.to_le_bytes());
        central.extend_from_slice(name.as_bytes());
    }
    let (start, size, count) = (out.len() as u32, central.len() as u32, files.len() as u16);
    out.extend_from_slice(&central);
    out.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    out.extend_from_slice(&[0; 4]); // this disk, the central directory's disk
    out.extend_from_slice(&count.to_le_bytes());
    out.extend_from_slice(&count.to_le_bytes());
    out.extend_from_slice(&size.to_le_bytes());
    out.extend_from_slice(&start.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn u16_at(b: &[u8], i: usize) -> usize {
        usize::from(u16::from_le_bytes([b[i], b[i + 1]]))
    }
    fn u32_at(b: &[u8], i: usize) -> usize {
        u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]) as usize
    }

    #[test]
    fn crc32_check_value() {
        // The check value of CRC-32/ISO-HDLC (the catalogue's "123456789" entry).
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    /// Reads the archive back from its end record, through the central directory
    /// to each local header, the way an unzipper does.
    #[test]
    fn entries_read_back_from_the_central_directory() {
        let files: [(&str, &[u8]); 3] =
            [("facebake/__init__.py", b"print('hi')\n"), ("facebake/empty.txt", b""), ("a/b/c.bin", &[0, 255, 7])];
        let zip = stored(&files).unwrap();
        let end = zip.len() - 22;
        assert_eq!(u32_at(&zip, end), 0x0605_4b50);
        assert_eq!(u16_at(&zip, end + 10), files.len());
        let mut at = u32_at(&zip, end + 16);
        assert_eq!(at + u32_at(&zip, end + 12), end);
        for (name, data) in files {
            assert_eq!(u32_at(&zip, at), 0x0201_4b50);
            assert_eq!(u16_at(&zip, at + 10), 0, "stored");
            assert_eq!(u32_at(&zip, at + 16), crc32(data) as usize);
            assert_eq!(u32_at(&zip, at + 20), data.len());
            let name_len = u16_at(&zip, at + 28);
            assert_eq!(&zip[at + 46..at + 46 + name_len], name.as_bytes());
            let local = u32_at(&zip, at + 42);
            assert_eq!(u32_at(&zip, local), 0x0403_4b50);
            let body = local + 30 + u16_at(&zip, local + 26) + u16_at(&zip, local + 28);
            assert_eq!(&zip[body..body + data.len()], data);
            at += 46 + name_len;
        }
        assert_eq!(at, end);
    }
}

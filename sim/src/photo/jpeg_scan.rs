//! Checks that a JPEG's entropy-coded data holds every block its frame
//! header promises, which the decoder does not: it fills whatever is missing
//! with grey and reports no error, so a file cut short and closed with an
//! end-of-image marker, or a header whose size was raised, decodes "fine".
//!
//! Input: the bytes of a JPEG file. Output: `Ok(())`, or a [`ScanError`]
//! saying which scan ran short (MCUs decoded of those expected) or where its
//! Huffman data broke.
//!
//! Method (ITU-T T.81, "Digital compression and coding of continuous-tone
//! still images", 1992): the marker segments are walked (B.2); for a
//! sequential Huffman frame (SOF0, SOF1) each scan's blocks are decoded
//! symbol by symbol with the canonical Huffman tables of its DHT segments
//! (C.2, F.2.2.3: MINCODE / MAXCODE / VALPTR per code length), skipping the
//! coefficient bits, and counted in MCUs: interleaved scans by MCU
//! (A.2.3), one-component scans by the component's own block grid (A.2.2).
//! Stuffed bytes (FF 00) are data; RSTn markers end a restart interval,
//! which must then hold exactly the DRI count of MCUs; any other marker ends
//! the scan, which must then hold all its MCUs.
//!
//! Deliberately not done: no coefficients, no pixels (the decoder's job);
//! scans that use a table the file does not define (Motion-JPEG frames,
//! which rely on the standard tables of Annex K), progressive, lossless
//! and arithmetic-coded frames are not checked (their
//! scans refine earlier ones, and counting them needs the whole coefficient
//! state), so for them only the end-of-image test of the caller applies.

/// What is wrong with the scan data.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ScanError {
    /// The scan's data ends before its last MCU.
    #[error("the data of scan {scan} ends after {decoded} of its {expected} MCUs")]
    Short {
        /// 1-based scan number.
        scan: usize,
        /// MCUs fully decoded.
        decoded: u64,
        /// MCUs the frame header calls for.
        expected: u64,
    },
    /// A restart interval holds another number of MCUs than DRI says.
    #[error("scan {scan}: a restart interval ends after {decoded} MCUs, not the {interval} the header sets (corrupt data)")]
    Restart {
        /// 1-based scan number.
        scan: usize,
        /// MCUs decoded in the interval.
        decoded: u64,
        /// DRI value.
        interval: u64,
    },
    /// A bit pattern that is no code of the Huffman table in use.
    #[error("scan {scan}: corrupt Huffman data after {decoded} of {expected} MCUs")]
    BadCode {
        /// 1-based scan number.
        scan: usize,
        /// MCUs decoded before it.
        decoded: u64,
        /// MCUs expected.
        expected: u64,
    },
    /// A marker segment that is malformed or cut off.
    #[error("malformed {0} segment")]
    Segment(&'static str),
}

/// Bits looked up at once by [`Huffman::fast`].
const FAST_BITS: u32 = 9;

/// A canonical Huffman table (T.81 F.2.2.3), with a look-up of the codes
/// of at most [`FAST_BITS`] bits.
#[derive(Clone, Debug)]
struct Huffman {
    /// Smallest code of each length 1..=16 (index 0 unused).
    min_code: [i32; 17],
    /// Largest code of each length, −1 when the length has no codes.
    max_code: [i32; 17],
    /// Index into `values` of the first code of each length.
    val_ptr: [usize; 17],
    values: Vec<u8>,
    /// By the next `FAST_BITS` bits: `(length << 8) | value` of the short
    /// code they start with, 0 when the code is longer.
    fast: Vec<u16>,
}

impl Huffman {
    fn new(counts: &[u8; 16], values: Vec<u8>) -> Huffman {
        let mut h = Huffman {
            min_code: [0; 17],
            max_code: [-1; 17],
            val_ptr: [0; 17],
            values,
            fast: vec![0; 1 << FAST_BITS],
        };
        let (mut code, mut k) = (0i32, 0usize);
        for len in 1..=16 {
            let n = usize::from(counts[len - 1]);
            if n > 0 {
                h.val_ptr[len] = k;
                h.min_code[len] = code;
                for j in 0..n {
                    let Some(&v) = h.values.get(k + j) else {
                        break;
                    };
                    if len as u32 <= FAST_BITS {
                        let shift = FAST_BITS - len as u32;
                        let first = ((code as usize + j) << shift) & ((1 << FAST_BITS) - 1);
                        for e in &mut h.fast[first..first + (1 << shift)] {
                            *e = ((len as u16) << 8) | u16::from(v);
                        }
                    }
                }
                code += n as i32;
                k += n;
                h.max_code[len] = code - 1;
            }
            code <<= 1;
        }
        h
    }
}

/// A component of the frame.
#[derive(Clone, Copy, Debug)]
struct Component {
    id: u8,
    h: u32,
    v: u32,
}

/// Entropy-coded bits of one scan, from `pos` on; stops at a marker.
struct Bits<'a> {
    data: &'a [u8],
    /// Next byte to load.
    pos: usize,
    /// Loaded bits, most significant first; zeros below the `n` real ones.
    buf: u64,
    n: u32,
    /// `pos` is at a marker (or the end of the file): nothing more to load.
    at_marker: bool,
}

impl<'a> Bits<'a> {
    fn new(data: &'a [u8], pos: usize) -> Bits<'a> {
        Bits {
            data,
            pos,
            buf: 0,
            n: 0,
            at_marker: false,
        }
    }

    /// Loads bytes until more than 56 bits are held or a marker is next;
    /// a stuffed FF 00 is the data byte FF.
    fn fill(&mut self) {
        while self.n <= 56 && !self.at_marker {
            let Some(&b) = self.data.get(self.pos) else {
                self.at_marker = true;
                break;
            };
            if b == 0xFF {
                if self.data.get(self.pos + 1) != Some(&0x00) {
                    self.at_marker = true;
                    break;
                }
                self.pos += 2;
            } else {
                self.pos += 1;
            }
            self.buf |= u64::from(b) << (56 - self.n);
            self.n += 8;
        }
    }

    /// Drops `k ≤ 16` bits; `None` when the scan's data holds fewer.
    fn skip(&mut self, k: u32) -> Option<()> {
        debug_assert!(k <= 16, "skip of {k} bits");
        if self.n < k {
            self.fill();
            if self.n < k {
                return None;
            }
        }
        self.buf <<= k;
        self.n -= k;
        Some(())
    }

    /// Decodes one symbol: `Ok(None)` past the data, `Err` for a bad code.
    fn decode(&mut self, h: &Huffman) -> Result<Option<u8>, ()> {
        if self.n < 16 {
            self.fill();
        }
        let peek = (self.buf >> 48) as u32;
        let e = h.fast[(peek >> (16 - FAST_BITS)) as usize];
        let (len, value) = if e != 0 {
            (u32::from(e >> 8), Some((e & 0xFF) as u8))
        } else {
            let mut found = (0, None);
            for len in FAST_BITS as usize + 1..=16 {
                let code = (peek >> (16 - len)) as i32;
                if code <= h.max_code[len] {
                    let k = h.val_ptr[len] + (code - h.min_code[len]) as usize;
                    found = (len as u32, Some(h.values.get(k).copied().ok_or(())?));
                    break;
                }
            }
            found
        };
        match value {
            // A code that needs bits past the data: the data ended.
            Some(_) if len > self.n => Ok(None),
            Some(v) => {
                self.buf <<= len;
                self.n -= len;
                Ok(Some(v))
            }
            None if self.n < 16 => Ok(None),
            None => Err(()),
        }
    }

    /// Drops what is left of the loaded bits and, if a marker follows,
    /// returns it (and steps past it).
    fn marker(&mut self) -> Option<u8> {
        self.buf = 0;
        self.n = 0;
        let mut p = self.pos;
        while p < self.data.len() && self.data[p] != 0xFF {
            p += 1;
        }
        while p + 1 < self.data.len() && self.data[p + 1] == 0xFF {
            p += 1;
        }
        let m = *self.data.get(p + 1)?;
        self.pos = p + 2;
        self.at_marker = false;
        Some(m)
    }
}

/// One block of a scan: `Ok(true)` decoded, `Ok(false)` the data ended.
fn block(bits: &mut Bits<'_>, dc: &Huffman, ac: &Huffman) -> Result<bool, ()> {
    let Some(s) = bits.decode(dc)? else {
        return Ok(false);
    };
    // A DC difference has at most 15 bits (12-bit samples; 11 for 8-bit).
    if s > 15 {
        return Err(());
    }
    if bits.skip(u32::from(s)).is_none() {
        return Ok(false);
    }
    let mut k = 1;
    while k < 64 {
        let Some(rs) = bits.decode(ac)? else {
            return Ok(false);
        };
        let (run, size) = (u32::from(rs >> 4), u32::from(rs & 15));
        if size == 0 {
            if run == 15 {
                k += 16;
                continue;
            }
            break; // end of block
        }
        k += run + 1;
        if k > 64 {
            return Err(());
        }
        if bits.skip(size).is_none() {
            return Ok(false);
        }
    }
    Ok(true)
}

fn u16_at(b: &[u8], i: usize) -> Option<usize> {
    Some(usize::from(u16::from_be_bytes([
        *b.get(i)?,
        *b.get(i + 1)?,
    ])))
}

/// Checks every scan of a sequential Huffman JPEG (see the module doc);
/// other frame types, and files whose first scan has no frame header
/// before it, pass unchecked.
pub fn check(bytes: &[u8]) -> Result<(), ScanError> {
    if bytes.get(..2) != Some(&[0xFF, 0xD8]) {
        return Ok(()); // not a JPEG stream: the decoder will say so
    }
    let mut dc: [Option<Huffman>; 4] = Default::default();
    let mut ac: [Option<Huffman>; 4] = Default::default();
    let mut frame: Option<(u32, u32, Vec<Component>)> = None;
    let mut restart = 0u64;
    let mut scan_no = 0usize;
    let mut i = 2;
    loop {
        // Next marker (fill bytes FF FF ... allowed).
        while bytes.get(i) == Some(&0xFF) && bytes.get(i + 1) == Some(&0xFF) {
            i += 1;
        }
        if bytes.get(i) != Some(&0xFF) {
            return Ok(()); // the caller's end-of-image test covers the rest
        }
        let Some(&m) = bytes.get(i + 1) else {
            return Ok(());
        };
        i += 2;
        match m {
            0xD9 => return Ok(()),
            0xD0..=0xD7 | 0x01 => continue,
            _ => {}
        }
        let len = u16_at(bytes, i).ok_or(ScanError::Segment("marker"))?;
        let seg = bytes
            .get(i + 2..i + len)
            .filter(|_| len >= 2)
            .ok_or(ScanError::Segment("marker"))?;
        match m {
            0xC0 | 0xC1 => {
                let bad = ScanError::Segment("SOF");
                let y = u16_at(seg, 1).ok_or(bad)? as u32;
                let x = u16_at(seg, 3).ok_or(ScanError::Segment("SOF"))? as u32;
                let nc = usize::from(*seg.get(5).ok_or(ScanError::Segment("SOF"))?);
                let mut comps = Vec::with_capacity(nc);
                for c in 0..nc {
                    let o = 6 + 3 * c;
                    let (&id, &hv) = (
                        seg.get(o).ok_or(ScanError::Segment("SOF"))?,
                        seg.get(o + 1).ok_or(ScanError::Segment("SOF"))?,
                    );
                    let (h, v) = (u32::from(hv >> 4), u32::from(hv & 15));
                    if !(1..=4).contains(&h) || !(1..=4).contains(&v) {
                        return Err(ScanError::Segment("SOF"));
                    }
                    comps.push(Component { id, h, v });
                }
                frame = Some((x, y, comps));
            }
            // Progressive, lossless, arithmetic-coded: not checked.
            0xC2 | 0xC3 | 0xC5..=0xC7 | 0xC9..=0xCB | 0xCD..=0xCF => return Ok(()),
            0xC4 => {
                let mut p = 0;
                while p < seg.len() {
                    let tc_th = seg[p];
                    let counts: [u8; 16] = seg
                        .get(p + 1..p + 17)
                        .and_then(|c| c.try_into().ok())
                        .ok_or(ScanError::Segment("DHT"))?;
                    let total: usize = counts.iter().map(|&c| usize::from(c)).sum();
                    let values = seg
                        .get(p + 17..p + 17 + total)
                        .ok_or(ScanError::Segment("DHT"))?
                        .to_vec();
                    let (class, id) = (tc_th >> 4, usize::from(tc_th & 15));
                    if id > 3 || class > 1 {
                        return Err(ScanError::Segment("DHT"));
                    }
                    let table = Some(Huffman::new(&counts, values));
                    if class == 0 {
                        dc[id] = table;
                    } else {
                        ac[id] = table;
                    }
                    p += 17 + total;
                }
            }
            0xDD => restart = u16_at(seg, 0).ok_or(ScanError::Segment("DRI"))? as u64,
            0xDA => {
                scan_no += 1;
                let Some((x, y, comps)) = &frame else {
                    return Ok(());
                };
                let ns = usize::from(*seg.first().ok_or(ScanError::Segment("SOS"))?);
                let mut tables = Vec::with_capacity(ns);
                let mut members = Vec::with_capacity(ns);
                for s in 0..ns {
                    let (&cid, &t) = (
                        seg.get(1 + 2 * s).ok_or(ScanError::Segment("SOS"))?,
                        seg.get(2 + 2 * s).ok_or(ScanError::Segment("SOS"))?,
                    );
                    let c = *comps
                        .iter()
                        .find(|c| c.id == cid)
                        .ok_or(ScanError::Segment("SOS"))?;
                    let (d, a) = (usize::from(t >> 4), usize::from(t & 15));
                    if d > 3 || a > 3 {
                        return Err(ScanError::Segment("SOS"));
                    }
                    let (Some(d), Some(a)) = (&dc[d], &ac[a]) else {
                        // No table given: Motion-JPEG frames leave out the
                        // standard tables of T.81 Annex K, which decoders
                        // supply. Not checked here.
                        return Ok(());
                    };
                    tables.push((d.clone(), a.clone()));
                    members.push(c);
                }
                if members.is_empty() {
                    return Err(ScanError::Segment("SOS"));
                }
                let hmax = comps.iter().map(|c| c.h).max().unwrap_or(1);
                let vmax = comps.iter().map(|c| c.v).max().unwrap_or(1);
                // Blocks per MCU of each member, and the MCU count.
                let (per_mcu, expected): (Vec<u32>, u64) = if members.len() == 1 {
                    let c = members[0];
                    let cw = (x * c.h).div_ceil(hmax);
                    let ch = (y * c.v).div_ceil(vmax);
                    (
                        vec![1],
                        u64::from(cw.div_ceil(8)) * u64::from(ch.div_ceil(8)),
                    )
                } else {
                    (
                        members.iter().map(|c| c.h * c.v).collect(),
                        u64::from(x.div_ceil(8 * hmax)) * u64::from(y.div_ceil(8 * vmax)),
                    )
                };
                let mut bits = Bits::new(bytes, i + len);
                let (mut decoded, mut in_interval) = (0u64, 0u64);
                'mcus: while decoded < expected {
                    for (k, &nb) in per_mcu.iter().enumerate() {
                        let (d, a) = &tables[k];
                        for _ in 0..nb {
                            match block(&mut bits, d, a) {
                                Ok(true) => {}
                                Ok(false) => break 'mcus,
                                Err(()) => {
                                    return Err(ScanError::BadCode {
                                        scan: scan_no,
                                        decoded,
                                        expected,
                                    })
                                }
                            }
                        }
                    }
                    decoded += 1;
                    in_interval += 1;
                    if restart > 0 && in_interval == restart && decoded < expected {
                        // The interval's data must end here, at an RSTn.
                        match bits.marker() {
                            Some(0xD0..=0xD7) => in_interval = 0,
                            _ => break 'mcus,
                        }
                    }
                }
                if decoded < expected {
                    // An RSTn reached early is corrupt data, not a short file.
                    if restart > 0 && in_interval < restart {
                        if let Some(0xD0..=0xD7) = bits.marker() {
                            return Err(ScanError::Restart {
                                scan: scan_no,
                                decoded: in_interval,
                                interval: restart,
                            });
                        }
                    }
                    return Err(ScanError::Short {
                        scan: scan_no,
                        decoded,
                        expected,
                    });
                }
                // Step to the marker after the scan's data.
                let mut p = bits.pos;
                let is_marker = |p: usize| {
                    bytes[p] == 0xFF && !matches!(bytes[p + 1], 0x00 | 0xD0..=0xD7 | 0xFF)
                };
                while p + 1 < bytes.len() && !is_marker(p) {
                    p += 1;
                }
                i = p;
                continue;
            }
            _ => {}
        }
        i += len;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_canonical_table_decodes_its_codes() {
        // Lengths: one code of 2 bits (00), two of 3 bits (010, 011).
        let mut counts = [0u8; 16];
        counts[1] = 1;
        counts[2] = 2;
        let h = Huffman::new(&counts, vec![5, 6, 7]);
        // 00 011 010, then ones (FF 00 is a stuffed FF): 5, 7, 6.
        let data = [0b0001_1010, 0xFF, 0x00, 0xFF, 0x00, 0xFF, 0x00, 0xFF, 0xD9];
        let mut b = Bits::new(&data, 0);
        assert_eq!(b.decode(&h), Ok(Some(5)));
        assert_eq!(b.decode(&h), Ok(Some(7)));
        assert_eq!(b.decode(&h), Ok(Some(6)));
        // 1111... is no code of this table.
        assert_eq!(b.decode(&h), Err(()));
        // Short of 16 real bits before the marker, no code: the data ended.
        let mut b = Bits::new(&data[5..], 0);
        assert_eq!(b.decode(&h), Ok(None));
        assert_eq!(b.marker(), Some(0xD9));
    }

    #[test]
    fn not_a_jpeg_and_an_empty_stream_pass_to_the_decoder() {
        assert_eq!(check(b"\x89PNG"), Ok(()));
        assert_eq!(check(&[0xFF, 0xD8, 0xFF, 0xD9]), Ok(()));
    }

    /// A 33 × 17 PIL JPEG, 4:2:0, restart marker every 2 MCUs (6 MCUs in
    /// all): accepted as it is, refused when damaged.
    const RST: &[u8] = include_bytes!("../../tests/jpeg/rst_420_33x17.jpg");
    const SOS: usize = 0x267;

    #[test]
    fn a_file_with_restart_intervals_passes_and_its_damage_does_not() {
        assert_eq!(check(RST), Ok(()));
        // Cut inside the scan and closed again with an end-of-image marker.
        for cut in [SOS + 40, (SOS + RST.len()) / 2, RST.len() - 12] {
            let mut short = RST[..cut].to_vec();
            short.extend_from_slice(&[0xFF, 0xD9]);
            assert!(check(&short).is_err(), "cut at {cut}");
        }
        // A restart marker written over the first interval's data.
        let mut early = RST.to_vec();
        early[SOS + 20..SOS + 22].copy_from_slice(&[0xFF, 0xD5]);
        assert!(check(&early).is_err());
        // A DC table whose symbols claim 64-bit differences: corrupt, and
        // no overlong shift.
        let mut wide = RST.to_vec();
        let dht = 0xb1;
        let values = dht + 4 + 1 + 16;
        for v in &mut wide[values..dht + 2 + 31] {
            *v = 64;
        }
        assert!(matches!(check(&wide), Err(ScanError::BadCode { .. })));
    }

    #[test]
    fn a_motion_jpeg_frame_without_tables_is_left_to_the_decoder() {
        // The four DHT segments removed: the scan names tables the file
        // does not define, as Motion-JPEG frames do.
        let mut mjpeg = RST[..0xb1].to_vec();
        mjpeg.extend_from_slice(&RST[0x261..]);
        assert_eq!(check(&mjpeg), Ok(()));
    }
}

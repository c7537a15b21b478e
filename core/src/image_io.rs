//! Image output: 8-bit sRGB PNG with the settings in a text chunk, linear f32 EXR; every file is
//! written to a temporary file beside the target and renamed over it, so a failed or interrupted
//! write never leaves a partial image (nor destroys an existing one).

use glam::Vec3;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A failed write.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct WriteError {
    /// The target file.
    pub path: PathBuf,
    /// What went wrong.
    pub message: String,
}

fn werr(path: &Path, message: impl std::fmt::Display) -> WriteError {
    WriteError {
        path: path.to_path_buf(),
        message: message.to_string(),
    }
}

/// The sRGB transfer curve (linear [0, 1] to encoded [0, 1]).
#[inline]
pub fn srgb_encode(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// The 8-bit sRGB code of linear `v` in [0, 1] by the curve itself.
#[inline]
fn srgb8_direct(v: f32) -> u8 {
    (srgb_encode(v) * 255.0 + 0.5) as u8
}

/// Per code `k` in 1..=255, the least linear value whose code is at least `k` (found by
/// bisection over the `f32`s of [0, 1], which are ordered as their bits): a code is then the
/// number of thresholds at or below the value, so no `powf` is needed per value.
fn srgb8_thresholds() -> &'static [f32; 255] {
    static T: std::sync::OnceLock<[f32; 255]> = std::sync::OnceLock::new();
    T.get_or_init(|| {
        std::array::from_fn(|i| {
            let k = i as u8 + 1;
            let (mut lo, mut hi) = (0u32, 1.0f32.to_bits());
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if srgb8_direct(f32::from_bits(mid)) >= k {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            f32::from_bits(lo)
        })
    })
}

/// Bins of [`srgb8_start`] over [0, 1].
const SRGB8_BINS: usize = 4096;

/// Per bin `j`, the code of linear `j / SRGB8_BINS`: a value's code is at least its bin's,
/// and at most one or two above it (the curve's steepest part spans under one code a bin).
fn srgb8_start() -> &'static [u8; SRGB8_BINS + 1] {
    static T: std::sync::OnceLock<[u8; SRGB8_BINS + 1]> = std::sync::OnceLock::new();
    T.get_or_init(|| {
        let t = srgb8_thresholds();
        std::array::from_fn(|j| {
            let v = j as f32 / SRGB8_BINS as f32;
            t.partition_point(|&x| x <= v) as u8
        })
    })
}

/// The two tables of [`srgb8`], looked up once per image rather than once per value.
#[derive(Clone, Copy)]
struct Srgb8 {
    start: &'static [u8; SRGB8_BINS + 1],
    thresholds: &'static [f32; 255],
}

impl Srgb8 {
    fn get() -> Srgb8 {
        Srgb8 {
            start: srgb8_start(),
            thresholds: srgb8_thresholds(),
        }
    }

    /// The code of `v`: its bin's code, raised past every threshold at or below `v`.
    #[inline(always)]
    fn code(self, v: f32) -> u8 {
        let v = v.clamp(0.0, 1.0); // NaN clamps to NaN, which no threshold is below
        // NaN and the clamped range map into the table (a NaN casts to bin 0).
        let j = ((v * SRGB8_BINS as f32) as usize).min(SRGB8_BINS);
        let mut k = self.start[j] as usize;
        while k < self.thresholds.len() && self.thresholds[k] <= v {
            k += 1;
        }
        k as u8
    }
}

/// The 8-bit sRGB code of linear `v` (clamped to [0, 1]; NaN is 0).
#[inline]
pub fn srgb8(v: f32) -> u8 {
    Srgb8::get().code(v)
}

/// Linear RGB to 8-bit sRGB: `value * exposure`, clamped to [0, 1], then the sRGB curve.
pub fn to_srgb8(pixels: &[Vec3], exposure: f32) -> Vec<u8> {
    let mut out = vec![0; pixels.len() * 3];
    to_srgb8_into(pixels, exposure, &mut out);
    out
}

/// [`to_srgb8`] into `out` (three bytes per pixel, `3 × pixels.len()` of them).
pub fn to_srgb8_into(pixels: &[Vec3], exposure: f32, out: &mut [u8]) {
    to_srgb8_toned_into(pixels, exposure, ToneCurve::Clip, out);
}

/// Linear RGB to 8-bit sRGB through a tone curve: `value * exposure`, then `tone`, clamped to
/// [0, 1], then the sRGB curve, into `out` (three bytes per pixel).
pub fn to_srgb8_toned_into(pixels: &[Vec3], exposure: f32, tone: ToneCurve, out: &mut [u8]) {
    assert_eq!(out.len(), pixels.len() * 3, "output size");
    let t = Srgb8::get();
    match tone {
        ToneCurve::Clip => {
            for (o, p) in out.chunks_exact_mut(3).zip(pixels) {
                o[0] = t.code(p.x * exposure);
                o[1] = t.code(p.y * exposure);
                o[2] = t.code(p.z * exposure);
            }
        }
        ToneCurve::Aces => {
            for (o, p) in out.chunks_exact_mut(3).zip(pixels) {
                o[0] = t.code(aces_narkowicz(p.x * exposure));
                o[1] = t.code(aces_narkowicz(p.y * exposure));
                o[2] = t.code(aces_narkowicz(p.z * exposure));
            }
        }
    }
}

/// The curve from exposed linear values to display values in [0, 1], before the sRGB
/// encoding: what the previewer shows and PNGs hold (EXRs stay linear).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ToneCurve {
    /// Values above 1 clip to white (the seed's and the default).
    #[default]
    Clip,
    /// The ACES filmic curve as Krzysztof Narkowicz fitted it (2015), per channel, on the value
    /// times 0.6 as in his fit: highlights roll off to white instead of clipping.
    Aces,
}

impl ToneCurve {
    /// Every curve, as the previewer lists them.
    pub const ALL: [ToneCurve; 2] = [ToneCurve::Clip, ToneCurve::Aces];

    /// Its name on the command line and in a PNG's settings.
    pub fn name(self) -> &'static str {
        match self {
            ToneCurve::Clip => "clip",
            ToneCurve::Aces => "aces",
        }
    }

    /// The curve of `name` ([`ToneCurve::name`]).
    pub fn parse(name: &str) -> Option<ToneCurve> {
        ToneCurve::ALL.into_iter().find(|c| c.name() == name)
    }

    /// The display value of exposed linear `v` (not yet clamped; [`srgb8`] clamps).
    pub fn apply(self, v: f32) -> f32 {
        match self {
            ToneCurve::Clip => v,
            ToneCurve::Aces => aces_narkowicz(v),
        }
    }
}

/// Narkowicz's fit: `x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14)` of `0.6 v` (0 for
/// negative and NaN input); rises monotonically from 0 toward 1.03, so it is clamped.
#[inline]
fn aces_narkowicz(v: f32) -> f32 {
    let x = v.max(0.0) * 0.6;
    (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)
}

/// Where [`write_atomically`] puts what it writes.
#[derive(Debug, PartialEq, Eq)]
enum Target {
    /// A regular file (or none yet) at this path: a temporary file beside it is renamed over it.
    /// A symbolic link is followed, so the link stays and the file it names is replaced.
    File(PathBuf),
    /// Something that exists and is not a regular file or a folder (`/dev/stdout`, a FIFO, a
    /// device): written in place, since a rename would replace the device node itself.
    InPlace(PathBuf),
}

fn target_of(path: &Path) -> Target {
    // A dangling link (or a path that does not exist) is taken as it is.
    let resolved = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    match std::fs::metadata(&resolved) {
        Ok(m) if !m.is_file() && !m.is_dir() => Target::InPlace(resolved),
        _ => Target::File(resolved),
    }
}

/// Writes `bytes` to `path` atomically through `write`: into a temporary file beside it, then
/// renamed over it, so that a failed write (a full disk) leaves any earlier file as it was.
/// A symbolic link is followed; a device or FIFO (`/dev/stdout`) is written in place.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    let target = match target_of(path) {
        Target::InPlace(dev) => {
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .open(&dev)
                .map_err(|e| werr(path, format!("cannot open: {e}")))?;
            // No fsync: pipes and terminals refuse it.
            return write(&mut f)
                .and_then(|_| f.flush())
                .map_err(|e| werr(path, format!("write failed: {e}")));
        }
        Target::File(t) => t,
    };
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if target.is_dir() {
        return Err(werr(path, "is a directory"));
    }
    if !dir.is_dir() {
        return Err(werr(
            path,
            format!("folder {} does not exist", dir.display()),
        ));
    }
    let mut builder = tempfile::Builder::new();
    builder.prefix(".penumbra-").suffix(".tmp");
    // A temporary file is private (0600) by default; the image it becomes should get the usual
    // permissions, so create it with 0666 and let the umask apply.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let mut tmp = builder.tempfile_in(&dir).map_err(|e| {
        werr(
            path,
            format!("cannot create a file in {}: {e}", dir.display()),
        )
    })?;
    write(tmp.as_file_mut()).map_err(|e| werr(path, format!("write failed: {e}")))?;
    tmp.as_file_mut()
        .flush()
        .and_then(|_| tmp.as_file().sync_all())
        .map_err(|e| werr(path, format!("write failed: {e}")))?;
    // The temporary file is removed if anything above failed (it is dropped).
    tmp.persist(&target)
        .map_err(|e| werr(path, format!("cannot replace the file: {}", e.error)))?;
    Ok(())
}

/// Encodes an 8-bit RGB PNG with `tEXt` chunks.
pub fn encode_png(
    width: u32,
    height: u32,
    rgb: &[u8],
    text: &[(&str, String)],
) -> Result<Vec<u8>, String> {
    let mut buf = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut buf, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        // fdeflate, made for PNG: much faster than the default (miniz) for slightly larger
        // files (README, Dependencies).
        enc.set_compression(png::Compression::Fast);
        for (k, v) in text {
            enc.add_text_chunk(k.to_string(), v.clone())
                .map_err(|e| e.to_string())?;
        }
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(rgb).map_err(|e| e.to_string())?;
        w.finish().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

/// Writes the image as an 8-bit sRGB PNG with `text` entries (e.g. the render settings).
pub fn write_png(
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[Vec3],
    exposure: f32,
    text: &[(&str, String)],
) -> Result<(), WriteError> {
    write_png_toned(path, width, height, pixels, exposure, ToneCurve::Clip, text)
}

/// [`write_png`] through the tone curve `tone`.
pub fn write_png_toned(
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[Vec3],
    exposure: f32,
    tone: ToneCurve,
    text: &[(&str, String)],
) -> Result<(), WriteError> {
    let mut rgb = vec![0; pixels.len() * 3];
    to_srgb8_toned_into(pixels, exposure, tone, &mut rgb);
    let data = encode_png(width, height, &rgb, text).map_err(|e| werr(path, e))?;
    write_atomically(path, |f| f.write_all(&data))
}

/// Writes the linear estimate as an f32 RGB OpenEXR file.
pub fn write_exr(path: &Path, width: u32, height: u32, pixels: &[Vec3]) -> Result<(), WriteError> {
    let flat: Vec<f32> = pixels.iter().flat_map(|p| p.to_array()).collect();
    let img = image::Rgb32FImage::from_raw(width, height, flat)
        .ok_or_else(|| werr(path, "image size mismatch"))?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::OpenExr)
        .map_err(|e| werr(path, e))?;
    let bytes = bytes.into_inner();
    write_atomically(path, |f| f.write_all(&bytes))
}

/// Reads an RGB EXR back (linear f32).
pub fn read_exr(path: &Path) -> Result<(u32, u32, Vec<Vec3>), String> {
    match image_kind(path)? {
        ImageKind::Exr => read_values(path),
        ImageKind::Png => Err(format!(
            "{}: an 8-bit sRGB PNG, not a linear EXR",
            path.display()
        )),
    }
}

/// Reads an 8-bit PNG's values as stored: sRGB codes over 255, in [0, 1] (not radiance: a PNG
/// is clipped and curved, and cannot be turned back into it).
pub fn read_png_values(path: &Path) -> Result<(u32, u32, Vec<Vec3>), String> {
    match image_kind(path)? {
        ImageKind::Png => read_values(path),
        ImageKind::Exr => Err(format!("{}: a linear EXR, not a PNG", path.display())),
    }
}

fn read_values(path: &Path) -> Result<(u32, u32, Vec<Vec3>), String> {
    let img = image::open(path)
        .map_err(|e| format!("{}: {e}", path.display()))?
        .to_rgb32f();
    let (w, h) = img.dimensions();
    Ok((
        w,
        h,
        img.pixels().map(|p| Vec3::new(p[0], p[1], p[2])).collect(),
    ))
}

/// The kinds of image file penumbra writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageKind {
    /// OpenEXR: linear radiance, floats.
    Exr,
    /// PNG: 8-bit sRGB, clipped.
    Png,
}

/// The kind of image in `path`, from its first bytes (not its name).
pub fn image_kind(path: &Path) -> Result<ImageKind, String> {
    use std::io::Read;
    let mut head = [0u8; 8];
    let n = std::fs::File::open(path)
        .and_then(|f| f.take(8).read(&mut head))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    if n >= 4 && head[..4] == [0x76, 0x2f, 0x31, 0x01] {
        Ok(ImageKind::Exr)
    } else if n == 8 && head == *b"\x89PNG\r\n\x1a\n" {
        Ok(ImageKind::Png)
    } else {
        Err(format!("{}: not an OpenEXR or PNG image", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The threshold table gives the curve's own codes: at and around every threshold and at
    /// a million spread values.
    #[test]
    fn srgb8_by_thresholds_equals_the_curve() {
        for &t in srgb8_thresholds() {
            let b = t.to_bits();
            for d in 0..8u32 {
                for x in [b.saturating_sub(d), b + d] {
                    let v = f32::from_bits(x).min(1.0);
                    assert_eq!(srgb8(v), srgb8_direct(v), "{v:e}");
                }
            }
        }
        let mut r = crate::sampling::Rng::new(3);
        for _ in 0..1_000_000 {
            let v = r.uniform().powi(3);
            assert_eq!(srgb8(v), srgb8_direct(v), "{v:e}");
        }
        assert_eq!(srgb8(f32::NAN), 0);
        assert_eq!(srgb8(-1.0), 0);
        assert_eq!(srgb8(7.0), 255);
    }

    /// The ACES fit against its formula's values, its shape (0 at 0, monotone, past 1 only
    /// for large values, which the encoding clamps), and the clip curve left as it was.
    #[test]
    fn aces_curve_values_and_shape() {
        let f = |v: f32| ToneCurve::Aces.apply(v);
        assert_eq!(f(0.0), 0.0);
        assert_eq!(f(-1.0), 0.0);
        assert_eq!(f(f32::NAN), 0.0);
        // x = 0.6: 0.6 (1.506 + 0.03) / (0.6 (1.458 + 0.59) + 0.14) = 0.9216 / 1.3688.
        assert!((f(1.0) - 0.9216 / 1.3688).abs() < 1e-6, "{}", f(1.0));
        let mut last = 0.0;
        for i in 1..2000 {
            let y = f(i as f32 * 0.01);
            assert!(y > last, "monotone at {i}");
            last = y;
        }
        assert!(f(1e6) > 1.0 && f(1e6) < 1.04);
        assert_eq!(ToneCurve::Clip.apply(3.5), 3.5);
        let px = [Vec3::new(0.2, 1.0, 8.0)];
        let mut a = [0u8; 3];
        to_srgb8_toned_into(&px, 1.0, ToneCurve::Aces, &mut a);
        assert_eq!(a, [srgb8(f(0.2)), srgb8(f(1.0)), srgb8(f(8.0))]);
        assert!(a[2] < 255, "a highlight rolls off instead of clipping");
        let mut c = [0u8; 3];
        to_srgb8_toned_into(&px, 1.0, ToneCurve::Clip, &mut c);
        assert_eq!(c.to_vec(), to_srgb8(&px, 1.0));
        for t in ToneCurve::ALL {
            assert_eq!(ToneCurve::parse(t.name()), Some(t));
        }
    }

    #[test]
    fn srgb_curve_known_values() {
        assert_eq!(
            to_srgb8(&[Vec3::new(0.0, 1.0, 2.0)], 1.0),
            vec![0, 255, 255]
        );
        // 0.5 linear is 188 in sRGB (0.7354 * 255 = 187.5 rounded up).
        assert_eq!(to_srgb8(&[Vec3::splat(0.5)], 1.0)[0], 188);
        assert_eq!(to_srgb8(&[Vec3::splat(0.25)], 2.0)[0], 188);
        assert_eq!(to_srgb8(&[Vec3::splat(f32::NAN)], 1.0)[0], 0);
    }

    #[test]
    fn png_round_trips_with_text() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        let px = vec![Vec3::new(1.0, 0.0, 0.5); 6];
        write_png(&p, 3, 2, &px, 1.0, &[("penumbra", "spp=4".into())]).unwrap();
        let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&p).unwrap()));
        let reader = dec.read_info().unwrap();
        let info = reader.info();
        assert_eq!((info.width, info.height), (3, 2));
        assert!(
            info.uncompressed_latin1_text
                .iter()
                .any(|t| t.keyword == "penumbra" && t.text == "spp=4")
        );
    }

    #[test]
    fn exr_round_trips_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.exr");
        let px: Vec<Vec3> = (0..12)
            .map(|i| Vec3::new(i as f32 * 0.37, 1e-6, 12.5))
            .collect();
        write_exr(&p, 4, 3, &px).unwrap();
        let (w, h, back) = read_exr(&p).unwrap();
        assert_eq!((w, h), (4, 3));
        assert_eq!(back, px);
    }

    #[cfg(unix)]
    #[test]
    fn written_images_are_not_private_temp_files() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        write_png(&p, 1, 1, &[Vec3::ONE], 1.0, &[]).unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        // The same mode as any file the user creates (0666 less the umask).
        let plain = dir.path().join("plain");
        std::fs::File::create(&plain).unwrap();
        assert_eq!(mode(&p), mode(&plain));
    }

    /// A symbolic link stays a link: the file it names gets the image.
    #[cfg(unix)]
    #[test]
    fn writing_through_a_link_replaces_the_file_it_names() {
        let dir = tempfile::tempdir().unwrap();
        let (real, link) = (dir.path().join("real.png"), dir.path().join("link.png"));
        std::fs::write(&real, b"old").unwrap();
        std::os::unix::fs::symlink(&real, &link).unwrap();
        write_png(&link, 1, 1, &[Vec3::ONE], 1.0, &[]).unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert!(std::fs::read(&real).unwrap().starts_with(b"\x89PNG"));
        // Nothing else was left in the folder (no temporary file).
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    /// A device is written in place, never renamed over (as root, a rename would replace
    /// `/dev/full` itself with a regular file); a full device is a clear error.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_device_is_written_in_place_and_a_full_one_is_an_error() {
        use std::os::unix::fs::FileTypeExt;
        let is_dev = |p: &str| std::fs::metadata(p).is_ok_and(|m| m.file_type().is_char_device());
        for dev in ["/dev/null", "/dev/full"] {
            if !is_dev(dev) {
                continue; // (a sandbox without it)
            }
            // Decided before anything is written, so a wrong decision fails here.
            assert_eq!(target_of(Path::new(dev)), Target::InPlace(dev.into()));
        }
        if is_dev("/dev/null") {
            write_png(Path::new("/dev/null"), 1, 1, &[Vec3::ONE], 1.0, &[]).unwrap();
            assert!(is_dev("/dev/null"));
        }
        if is_dev("/dev/full") {
            let e = write_png(Path::new("/dev/full"), 1, 1, &[Vec3::ONE], 1.0, &[]).unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.contains("/dev/full") && msg.contains("write failed"),
                "{msg}"
            );
            assert!(is_dev("/dev/full"));
        }
    }

    #[test]
    fn missing_folder_is_a_clear_error_and_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("no/such/dir/a.png");
        let e = write_png(&p, 1, 1, &[Vec3::ONE], 1.0, &[]).unwrap_err();
        assert!(e.to_string().contains("does not exist"), "{e}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}

//! Versioned binary checkpoints: everything a run needs to continue bit for bit.
//!
//! Layout (little-endian):
//!
//! ```text
//! magic        8 bytes  "SPHCKPT\0"
//! version      u32      FORMAT_VERSION; any other is refused
//! precision    u8       4 (f32) or 8 (f64)
//! dimension    u8       2 or 3
//! reserved     u16      0
//! length       u64      payload bytes
//! payload      case text and case directory (u64 length + UTF-8 each), output state,
//!              simulation state (registered fields after the original indices, their
//!              rates after the cached rates)
//! checksum     u64      FNV-1a of the payload
//! ```
//!
//! Reals are stored as `f64` (an `f32` converts to `f64` and back exactly). The simulation
//! state is [`sph_core::SimulationState`]: particles in their current order, time, step,
//! the locality-reordering counter, the original indices, the registered fields and the
//! rates the integrator carries into the next step (the advanced fields' included).

use std::path::Path;

use sph_core::{
    CachedRates, FieldKind, Particles, Real, RegisteredFields, SimulationState,
    SimulationStateView, SmoothingLength, Vector,
};

use crate::error::Error;
use crate::points::write_atomic;

/// The checkpoint format this build reads and writes.
pub const FORMAT_VERSION: u32 = 2;

const MAGIC: &[u8; 8] = b"SPHCKPT\0";

/// Where the output of a run stood when it was checkpointed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OutputState {
    /// Frames written so far: their times (the PVD series is rebuilt from them).
    pub frame_times: Vec<f64>,
    /// The next frame on the grid `k every` (frames written at a stop or at an end off the
    /// grid do not advance it).
    pub next_grid_frame: u64,
    /// Whether the frames had a boundary part.
    pub boundary_part: bool,
    /// The simulated time of the next checkpoint, if periodic checkpoints are on.
    pub next_checkpoint: Option<f64>,
}

/// A checkpoint: the case it was run from, the output state and the simulation state.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint<R: Real, const D: usize> {
    /// The case text, with any overrides applied.
    pub case_text: String,
    /// The directory the case's relative paths (mesh files) are resolved from.
    pub case_dir: String,
    /// The output state.
    pub output: OutputState,
    /// The simulation state.
    pub state: SimulationState<R, D>,
}

/// What the header says, read before the typed payload (to pick the precision and
/// dimension to read it with).
#[derive(Clone, Debug, PartialEq)]
pub struct CheckpointHeader {
    /// Bytes per real: 4 or 8.
    pub precision: u8,
    /// 2 or 3.
    pub dimension: u8,
    /// The case text.
    pub case_text: String,
    /// The directory of the case's relative paths.
    pub case_dir: String,
}

impl<R: Real, const D: usize> Checkpoint<R, D> {
    /// Writes the checkpoint at `path` (atomically; [`write_checkpoint`]).
    pub fn write(&self, path: &Path) -> Result<(), Error> {
        write_checkpoint(
            path,
            &self.case_text,
            &self.case_dir,
            &self.output,
            self.state.view(),
        )
    }

    /// Reads a checkpoint written with precision `R` and dimension `D`.
    pub fn read(path: &Path) -> Result<Self, Error> {
        let bytes = std::fs::read(path).map_err(|e| Error::file(path, e))?;
        let (header, mut d) = open(path, &bytes)?;
        let bad = |reason: String| Error::Checkpoint {
            path: path.to_path_buf(),
            reason,
        };
        if usize::from(header.precision) != std::mem::size_of::<R>()
            || usize::from(header.dimension) != D
        {
            return Err(bad(format!(
                "written for {}-byte reals in {}D, read as {}-byte reals in {D}D",
                header.precision,
                header.dimension,
                std::mem::size_of::<R>()
            )));
        }
        let (case_text, case_dir) = (header.case_text, header.case_dir);
        let frames = d.len(8)?;
        let frame_times = (0..frames).map(|_| d.f64()).collect::<Result<_, _>>()?;
        let next_grid_frame = d.u64()?;
        let boundary_part = d.u8()? == 1;
        let has_next = d.u8()? == 1;
        let next = d.f64()?;
        let output = OutputState {
            frame_times,
            next_grid_frame,
            boundary_part,
            next_checkpoint: has_next.then_some(next),
        };
        let time = R::of(d.f64()?);
        let step = d.u64()?;
        let evaluations_since_reorder = d.u32()?;
        let n = d.len(D * 16)?;
        let h = match d.u8()? {
            0 => SmoothingLength::Uniform(R::of(d.f64()?)),
            1 => SmoothingLength::PerParticle(d.reals(n)?),
            other => return Err(bad(format!("unknown smoothing-length tag {other}"))),
        };
        let x = d.vectors::<R, D>(n)?;
        let v = d.vectors::<R, D>(n)?;
        let m = d.reals(n)?;
        let rho = d.reals(n)?;
        let p = d.reals(n)?;
        let original_index = (0..n).map(|_| d.u32()).collect::<Result<_, _>>()?;
        let fields = d.fields::<R, D>(n)?;
        let rates = match d.u8()? {
            0 => None,
            1 => Some(CachedRates {
                acceleration: d.vectors::<R, D>(n)?,
                density_rate: d.reals(n)?,
                fields: d.fields::<R, D>(n)?,
            }),
            other => return Err(bad(format!("unknown rates tag {other}"))),
        };
        if !d.rest.is_empty() {
            return Err(bad(format!("{} unread bytes in the payload", d.rest.len())));
        }
        let particles = Particles::new(x, v, m, rho, h)?.with_pressure(p)?;
        Ok(Checkpoint {
            case_text,
            case_dir,
            output,
            state: SimulationState {
                particles,
                time,
                step,
                original_index,
                evaluations_since_reorder,
                fields,
                rates,
            },
        })
    }
}

/// Reads only the header and case text of a checkpoint.
pub fn read_header(path: &Path) -> Result<CheckpointHeader, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, e))?;
    open(path, &bytes).map(|(h, _)| h)
}

/// Checks magic, version, length and checksum; returns the header and a decoder
/// positioned after the case text.
fn open<'a>(path: &'a Path, bytes: &'a [u8]) -> Result<(CheckpointHeader, Decoder<'a>), Error> {
    let bad = |reason: &str| Error::Checkpoint {
        path: path.to_path_buf(),
        reason: reason.to_owned(),
    };
    if bytes.len() < 24 || &bytes[..8] != MAGIC {
        return Err(bad("no checkpoint signature at the start of the file"));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION {
        return Err(Error::CheckpointVersion {
            path: path.to_path_buf(),
            found: version,
            expected: FORMAT_VERSION,
        });
    }
    let (precision, dimension) = (bytes[12], bytes[13]);
    if !matches!(precision, 4 | 8) || !matches!(dimension, 2 | 3) {
        return Err(bad("unknown precision or dimension in the header"));
    }
    let length = u64::from_le_bytes(bytes[16..24].try_into().expect("8 bytes"));
    let rest = &bytes[24..];
    if length.checked_add(8) != Some(rest.len() as u64) {
        return Err(bad(
            "truncated or extended: the payload length does not match",
        ));
    }
    let (payload, sum) = rest.split_at(rest.len() - 8);
    if fnv1a(payload).to_le_bytes() != sum {
        return Err(bad("checksum mismatch: the file is damaged"));
    }
    let mut d = Decoder {
        path,
        rest: payload,
    };
    let case_text =
        String::from_utf8(d.bytes()?.to_vec()).map_err(|_| bad("the case text is not UTF-8"))?;
    let case_dir = String::from_utf8(d.bytes()?.to_vec())
        .map_err(|_| bad("the case directory is not UTF-8"))?;
    Ok((
        CheckpointHeader {
            precision,
            dimension,
            case_text,
            case_dir,
        },
        d,
    ))
}

/// Writes a checkpoint of `state` at `path` (atomically), without copying it: what
/// [`Checkpoint::write`] writes. The payload is streamed into the file as it is encoded,
/// after a first pass that only counts its bytes for the header, so no copy of it is held
/// in memory.
pub fn write_checkpoint<R: Real, const D: usize>(
    path: &Path,
    case_text: &str,
    case_dir: &str,
    output: &OutputState,
    state: SimulationStateView<'_, R, D>,
) -> Result<(), Error> {
    let mut counted = Encoder(ByteCount(0));
    encode_payload(&mut counted, case_text, case_dir, output, &state);
    let length = counted.0.0;
    write_atomic(path, |w| {
        use std::io::Write;
        w.write_all(MAGIC)?;
        w.write_all(&FORMAT_VERSION.to_le_bytes())?;
        w.write_all(&[std::mem::size_of::<R>() as u8, D as u8, 0, 0])?;
        w.write_all(&length.to_le_bytes())?;
        let mut payload = Encoder(HashingWriter {
            out: &mut *w,
            hash: FNV_OFFSET,
            error: None,
        });
        encode_payload(&mut payload, case_text, case_dir, output, &state);
        let HashingWriter { hash, error, .. } = payload.0;
        if let Some(e) = error {
            return Err(e);
        }
        w.write_all(&hash.to_le_bytes())
    })
}

/// The payload, in the layout of the module docs.
fn encode_payload<R: Real, const D: usize, S: Sink>(
    payload: &mut Encoder<S>,
    case_text: &str,
    case_dir: &str,
    output: &OutputState,
    state: &SimulationStateView<'_, R, D>,
) {
    payload.bytes(case_text.as_bytes());
    payload.bytes(case_dir.as_bytes());
    let out = output;
    payload.u64(out.frame_times.len() as u64);
    for &t in &out.frame_times {
        payload.f64(t);
    }
    payload.u64(out.next_grid_frame);
    payload.u8(u8::from(out.boundary_part));
    payload.u8(u8::from(out.next_checkpoint.is_some()));
    payload.f64(out.next_checkpoint.unwrap_or(0.0));
    let s = state;
    let n = s.particles.len();
    payload.f64(s.time.to_f64());
    payload.u64(s.step);
    payload.u32(s.evaluations_since_reorder);
    payload.u64(n as u64);
    match s.particles.smoothing_length() {
        SmoothingLength::Uniform(h) => {
            payload.u8(0);
            payload.f64(h.to_f64());
        }
        SmoothingLength::PerParticle(h) => {
            payload.u8(1);
            payload.reals(h);
        }
    }
    payload.vectors(s.particles.x());
    payload.vectors(s.particles.v());
    payload.reals(s.particles.m());
    payload.reals(s.particles.rho());
    payload.reals(s.particles.p());
    for &k in s.original_index {
        payload.u32(k);
    }
    payload.fields(s.fields);
    match &s.rates {
        Some(r) => {
            payload.u8(1);
            payload.vectors(r.acceleration);
            payload.reals(r.density_rate);
            payload.fields(r.fields);
        }
        None => payload.u8(0),
    }
}

/// FNV-1a's offset basis.
const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a, 64 bit: catches damage, not tampering.
fn fnv1a(bytes: &[u8]) -> u64 {
    fnv1a_continue(FNV_OFFSET, bytes)
}

/// FNV-1a of what `hash` covers followed by `bytes`.
fn fnv1a_continue(hash: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(hash, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Where an [`Encoder`] puts its bytes.
trait Sink {
    fn put(&mut self, bytes: &[u8]);
}

/// Counts the bytes (the first pass, for the header's length).
struct ByteCount(u64);

impl Sink for ByteCount {
    fn put(&mut self, bytes: &[u8]) {
        self.0 += bytes.len() as u64;
    }
}

/// Writes the bytes and hashes them; the first error stops the writes and is kept.
struct HashingWriter<W> {
    out: W,
    hash: u64,
    error: Option<std::io::Error>,
}

impl<W: std::io::Write> Sink for HashingWriter<W> {
    fn put(&mut self, bytes: &[u8]) {
        if self.error.is_some() {
            return;
        }
        match self.out.write_all(bytes) {
            Ok(()) => self.hash = fnv1a_continue(self.hash, bytes),
            Err(e) => self.error = Some(e),
        }
    }
}

struct Encoder<S>(S);

impl<S: Sink> Encoder<S> {
    fn u8(&mut self, v: u8) {
        self.0.put(&[v]);
    }
    fn u32(&mut self, v: u32) {
        self.0.put(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.put(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.put(&v.to_le_bytes());
    }
    fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.0.put(b);
    }
    fn reals<R: Real>(&mut self, values: &[R]) {
        for v in values {
            self.f64(v.to_f64());
        }
    }
    fn vectors<R: Real, const D: usize>(&mut self, values: &[Vector<R, D>]) {
        for v in values {
            for k in 0..D {
                self.f64(v[k].to_f64());
            }
        }
    }
    /// Registered fields: their count, then per field its name, kind tag (0 scalar,
    /// 1 vector, 2 tensor) and flat values.
    fn fields<R: Real, const D: usize>(&mut self, fields: &RegisteredFields<R, D>) {
        self.u64(fields.len() as u64);
        for f in fields.iter() {
            self.bytes(f.name().as_bytes());
            self.u8(match f.kind() {
                FieldKind::Scalar => 0,
                FieldKind::Vector => 1,
                FieldKind::Tensor => 2,
            });
            self.reals(f.values());
        }
    }
}

struct Decoder<'a> {
    path: &'a Path,
    rest: &'a [u8],
}

impl<'a> Decoder<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], Error> {
        if self.rest.len() < n {
            return Err(Error::Checkpoint {
                path: self.path.to_path_buf(),
                reason: "the payload ends early".into(),
            });
        }
        let (head, tail) = self.rest.split_at(n);
        self.rest = tail;
        Ok(head)
    }
    fn u8(&mut self) -> Result<u8, Error> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, Error> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    fn u64(&mut self) -> Result<u64, Error> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn f64(&mut self) -> Result<f64, Error> {
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    /// A count whose items take at least `min_item_bytes` each: refuses counts the rest of
    /// the payload cannot hold, before anything is allocated for them.
    fn len(&mut self, min_item_bytes: usize) -> Result<usize, Error> {
        let n = self.u64()?;
        if n.saturating_mul(min_item_bytes.max(1) as u64) > self.rest.len() as u64 {
            return Err(Error::Checkpoint {
                path: self.path.to_path_buf(),
                reason: format!("a count of {n} exceeds the payload"),
            });
        }
        Ok(n as usize)
    }
    fn bytes(&mut self) -> Result<&'a [u8], Error> {
        let n = self.len(1)?;
        self.take(n)
    }
    fn reals<R: Real>(&mut self, n: usize) -> Result<Vec<R>, Error> {
        (0..n).map(|_| self.f64().map(R::of)).collect()
    }
    fn fields<R: Real, const D: usize>(
        &mut self,
        n: usize,
    ) -> Result<RegisteredFields<R, D>, Error> {
        let count = self.len(9)?;
        let mut fields = RegisteredFields::new(n);
        for _ in 0..count {
            let name =
                String::from_utf8(self.bytes()?.to_vec()).map_err(|_| Error::Checkpoint {
                    path: self.path.to_path_buf(),
                    reason: "a registered field's name is not UTF-8".into(),
                })?;
            let kind = match self.u8()? {
                0 => FieldKind::Scalar,
                1 => FieldKind::Vector,
                2 => FieldKind::Tensor,
                other => {
                    return Err(Error::Checkpoint {
                        path: self.path.to_path_buf(),
                        reason: format!("unknown kind tag {other} of field {name:?}"),
                    });
                }
            };
            let values = self.reals(n * kind.components(D))?;
            fields.register(name, kind, values)?;
        }
        Ok(fields)
    }
    fn vectors<R: Real, const D: usize>(&mut self, n: usize) -> Result<Vec<Vector<R, D>>, Error> {
        (0..n)
            .map(|_| {
                let mut v = Vector::<R, D>::zeros();
                for k in 0..D {
                    v[k] = R::of(self.f64()?);
                }
                Ok(v)
            })
            .collect()
    }
}

//! Which layout an ODE log uses, found from its first bytes: each
//! candidate reads them, the first that reads them consistently is used.

use crate::ode_error::OdeError;
use crate::ode_layout::{parse, Check, Header, Layout, Parsed, Problem};
use crate::ode_meta::LogKind;
use std::io::Read;

/// Bytes each candidate layout reads to be chosen.
pub(crate) const PROBE_BYTES: usize = 64 * 1024;
/// The gzip magic.
pub(crate) const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// Reads the record at the front of `bytes`, accepting a final record
/// without its newline when nothing follows.
pub(crate) fn read_at(
    layout: Layout,
    bytes: &[u8],
    ended: bool,
    check: Check,
    bsm_log: bool,
) -> Result<Parsed, Problem> {
    match parse(layout, bytes, check, bsm_log) {
        Err(Problem::Short(need)) if ended && layout.newline && bytes.len() + 1 == need => {
            let bare = Layout {
                newline: false,
                ..layout
            };
            parse(bare, bytes, check, bsm_log)
        }
        other => other,
    }
}

/// How a candidate layout read the start of a log.
pub(crate) struct Probe {
    records: usize,
    consumed: usize,
    highest_source: u32,
    failure: Option<String>,
    /// Bytes needed and left when the log ends inside a record.
    cut: Option<(usize, usize)>,
}

fn probe(layout: Layout, bytes: &[u8], ended: bool, bsm_log: bool, check: Check) -> Probe {
    let mut p = Probe {
        records: 0,
        consumed: 0,
        highest_source: 0,
        failure: None,
        cut: None,
    };
    while p.consumed < bytes.len() {
        let rest = &bytes[p.consumed..];
        match read_at(layout, rest, ended, check, bsm_log) {
            Ok(parsed) => {
                p.records += 1;
                p.consumed += parsed.record_len;
                p.highest_source = p.highest_source.max(parsed.fields.source.unwrap_or(0));
            }
            Err(Problem::Short(need)) => {
                if ended {
                    p.cut = Some((need, rest.len()));
                    p.failure = Some(format!(
                        "record {} at byte {} is cut off ({need} bytes needed, {} left)",
                        p.records + 1,
                        p.consumed,
                        rest.len()
                    ));
                }
                break;
            }
            Err(Problem::Invalid(reason)) => {
                p.failure = Some(format!(
                    "record {} at byte {}: {reason}",
                    p.records + 1,
                    p.consumed
                ));
                break;
            }
        }
    }
    p
}

/// The layout of a log from its first bytes, and its kind; or why no
/// layout fits. `hint` is the kind the file name says.
pub(crate) fn choose(
    bytes: &[u8],
    ended: bool,
    hint: Option<LogKind>,
) -> Result<(Layout, Option<LogKind>, Probe), OdeError> {
    let bsm_log = hint == Some(LogKind::Bsm);
    let mut tried = Vec::new();
    let mut best: Option<(Layout, Probe)> = None;
    // A log cut inside its first record, as the likeliest layout sees it.
    let mut first_cut = None;
    for layout in LogKind::candidates(hint) {
        let p = probe(layout, bytes, ended, bsm_log, Check::Plausible);
        if p.failure.is_none() && p.records > 0 {
            best = Some((layout, p));
            break;
        }
        tried.push((
            layout.name(),
            p.failure
                .clone()
                .unwrap_or_else(|| "no whole record in the first bytes".into()),
        ));
        first_cut = first_cut.or(p.cut.filter(|_| p.records == 0));
        if best.as_ref().is_none_or(|(_, b)| p.records > b.records) {
            best = Some((layout, p));
        }
    }
    if best.as_ref().is_none_or(|(_, b)| b.records == 0) && first_cut.is_none() {
        best = structural(bytes, ended, hint).or(best);
    }
    match best {
        Some((layout, p)) if p.records > 0 => {
            let kind = kind_of(layout, hint, bytes, ended);
            Ok((layout, kind, p))
        }
        _ => Err(match first_cut {
            Some((needed, available)) => OdeError::Truncated {
                record: 1,
                offset: 0,
                needed,
                available,
            },
            None => OdeError::NoLayout { tried },
        }),
    }
}

/// For a log whose times or positions are not plausible (a logger without
/// a fix): the layout that reads every record of the first bytes by the
/// layout's own rules alone, at least two of them or all there is.
fn structural(bytes: &[u8], ended: bool, hint: Option<LogKind>) -> Option<(Layout, Probe)> {
    let bsm_log = hint == Some(LogKind::Bsm);
    LogKind::candidates(hint)
        .into_iter()
        .map(|layout| (layout, probe(layout, bytes, ended, bsm_log, Check::Layout)))
        .filter(|(_, p)| p.failure.is_none() && (p.records >= 2 || p.consumed == bytes.len()))
        .reduce(|a, b| if b.1.records > a.1.records { b } else { a })
}

/// Whether a plausible record starts at the front of `bytes` and is
/// followed by another (or by the end of the log): where to resume after
/// damage.
pub(crate) fn starts_here(layout: Layout, bytes: &[u8], ended: bool, bsm_log: bool) -> bool {
    let Ok(first) = read_at(layout, bytes, ended, Check::Plausible, bsm_log) else {
        return false;
    };
    let rest = &bytes[first.record_len..];
    (rest.is_empty() && ended)
        || matches!(
            read_at(layout, rest, ended, Check::Plausible, bsm_log),
            Ok(_) | Err(Problem::Short(_))
        )
}

/// For a log whose first record no layout reads: the layout that reads
/// the most records from the first place where one fits, and that place.
pub(crate) fn choose_after_damage(
    bytes: &[u8],
    ended: bool,
    hint: Option<LogKind>,
) -> Option<(Layout, Option<LogKind>, usize)> {
    let bsm_log = hint == Some(LogKind::Bsm);
    let mut best: Option<(Layout, usize, usize)> = None;
    for layout in LogKind::candidates(hint) {
        let Some(skip) =
            (1..bytes.len()).find(|&at| starts_here(layout, &bytes[at..], ended, bsm_log))
        else {
            continue;
        };
        let p = probe(layout, &bytes[skip..], ended, bsm_log, Check::Plausible);
        if p.failure.is_none() && best.is_none_or(|(_, _, records)| p.records > records) {
            best = Some((layout, skip, p.records));
        }
    }
    best.map(|(layout, skip, _)| (layout, kind_of(layout, hint, &bytes[skip..], ended), skip))
}

/// The kind of a log in `layout`: the hint, else what the layout (or, in
/// the 2018 layout, the sources in `bytes`) says.
fn kind_of(layout: Layout, hint: Option<LogKind>, bytes: &[u8], ended: bool) -> Option<LogKind> {
    hint.or(match layout.header {
        Header::Bsm2017 => Some(LogKind::Bsm),
        Header::RxMsg2017 => Some(LogKind::RxMsg),
        Header::DnMsg => Some(LogKind::DnMsg),
        // Only rxMsg numbers sources beyond EV/RV.
        Header::Source2018
            if probe(layout, bytes, ended, false, Check::Layout).highest_source >= 2 =>
        {
            Some(LogKind::RxMsg)
        }
        Header::Source2018 => None,
    })
}

/// Inflates as much of a gzip prefix as it holds.
fn inflate_prefix(prefix: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    // A cut-off stream ends in an error after everything it could inflate.
    let _ = flate2::read::MultiGzDecoder::new(prefix)
        .take(PROBE_BYTES as u64)
        .read_to_end(&mut out);
    out
}

/// Whether `prefix` (the first bytes of a file, gzip or not) reads as an
/// ODE log in some layout: at least two consistent records, or one that
/// fills the prefix exactly. For content detection.
pub fn sniff(prefix: &[u8]) -> bool {
    let inflated;
    let bytes = if prefix.starts_with(&GZIP_MAGIC) {
        inflated = inflate_prefix(prefix);
        &inflated[..]
    } else {
        prefix
    };
    // Plausible times and positions only: content detection must not
    // take other binary data for a log.
    LogKind::candidates(None).into_iter().any(|layout| {
        let p = probe(layout, bytes, false, false, Check::Plausible);
        p.failure.is_none() && (p.records >= 2 || (p.records == 1 && p.consumed == bytes.len()))
    })
}

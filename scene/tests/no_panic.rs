//! Bad scene files never panic, abort or allocate without bound: every shipped scene with random
//! edits (a number replaced, lines deleted or duplicated, the file truncated, bytes changed)
//! either builds into a scene whose counts are in range, or fails with an error at a line and
//! column of the file. No other kind of error may come out of a file.
//!
//! The bound: parsing and building one file, then binning its first view, may raise the heap by
//! at most [`HEAP_BOUND`] above where it was. A counting global allocator measures the peak of
//! every case (and of the largest scene the ranges allow, which sets the bound's scale).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use fg_scene::{GridConfig, SceneError, build_clusters, limits, load_scene};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

/// The most the heap may grow while one scene file is parsed, built and binned.
const HEAP_BOUND: usize = 16 << 20;

struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let pointer = unsafe { System.alloc(layout) };
        if !pointer.is_null() {
            let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(live, Ordering::Relaxed);
        }
        pointer
    }

    unsafe fn dealloc(&self, pointer: *mut u8, layout: Layout) {
        unsafe { System.dealloc(pointer, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// The tests of this file measure one heap: one runs at a time.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// How far the heap rose above its level at the start while `work` ran.
fn heap_growth<T>(work: impl FnOnce() -> T) -> (T, usize) {
    let base = LIVE.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let result = work();
    (result, PEAK.load(Ordering::Relaxed).saturating_sub(base))
}

fn shipped_scenes() -> Vec<(String, String)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut scenes: Vec<(String, String)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .filter(|path| path.extension().is_some_and(|e| e == "ron"))
        .map(|path| {
            let text = std::fs::read_to_string(&path).unwrap();
            (path.display().to_string(), text)
        })
        .collect();
    scenes.sort();
    assert!(!scenes.is_empty());
    scenes
}

/// Numbers an edit puts in place of another: each range's edges and past them, the issue's
/// 99999999 and u32::MAX, floats that overflow or are not numbers.
const NUMBERS: [&str; 16] = [
    "0",
    "1",
    "-1",
    "2",
    "65",
    "257",
    "4097",
    "99999999",
    "4294967295",
    "-0.0",
    "0.5",
    "1e7",
    "1e39",
    "-3.5e38",
    "NaN",
    "180.0",
];

/// Byte spans of the numbers in `text`.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut at = 0;
    while at < bytes.len() {
        let starts = bytes[at].is_ascii_digit()
            || (bytes[at] == b'-' && bytes.get(at + 1).is_some_and(u8::is_ascii_digit));
        if starts && (at == 0 || !bytes[at - 1].is_ascii_alphanumeric()) {
            let end = (at + 1..bytes.len())
                .find(|&i| !(bytes[i].is_ascii_digit() || b".eE-".contains(&bytes[i])))
                .unwrap_or(bytes.len());
            spans.push((at, end));
            at = end;
        } else {
            at += 1;
        }
    }
    spans
}

/// One edit of a scene file.
#[derive(Clone, Debug)]
enum Edit {
    Number { which: usize, value: usize },
    DeleteLine(usize),
    DuplicateLine(usize),
    Truncate(usize),
    DeleteByte(usize),
    InsertByte(usize, u8),
}

fn apply(text: &str, edit: &Edit) -> String {
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let spans = numbers(text);
    match *edit {
        Edit::Number { .. } if spans.is_empty() => text.to_string(),
        Edit::DeleteLine(_) | Edit::DuplicateLine(_) if lines.is_empty() => text.to_string(),
        Edit::Number { which, value } => {
            let (start, end) = spans[which % spans.len()];
            format!(
                "{}{}{}",
                &text[..start],
                NUMBERS[value % NUMBERS.len()],
                &text[end..]
            )
        }
        Edit::DeleteLine(line) => {
            let line = line % lines.len();
            lines
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != line)
                .map(|(_, l)| *l)
                .collect()
        }
        Edit::DuplicateLine(line) => {
            let line = line % lines.len();
            let mut out: Vec<&str> = lines.clone();
            out.insert(line, lines[line]);
            out.concat()
        }
        Edit::Truncate(at) => {
            let mut bytes = text.as_bytes().to_vec();
            bytes.truncate(at % (bytes.len() + 1));
            String::from_utf8_lossy(&bytes).into_owned()
        }
        Edit::DeleteByte(at) => {
            let mut bytes = text.as_bytes().to_vec();
            if !bytes.is_empty() {
                bytes.remove(at % bytes.len());
            }
            String::from_utf8_lossy(&bytes).into_owned()
        }
        Edit::InsertByte(at, byte) => {
            let mut bytes = text.as_bytes().to_vec();
            let byte = b"0123456789,()[]:\"abz -.e"[byte as usize % 24];
            bytes.insert(at % (bytes.len() + 1), byte);
            String::from_utf8_lossy(&bytes).into_owned()
        }
    }
}

fn edit_strategy() -> impl Strategy<Value = Edit> {
    prop_oneof![
        4 => (any::<usize>(), any::<usize>()).prop_map(|(which, value)| Edit::Number { which, value }),
        1 => any::<usize>().prop_map(Edit::DeleteLine),
        1 => any::<usize>().prop_map(Edit::DuplicateLine),
        1 => any::<usize>().prop_map(Edit::Truncate),
        1 => any::<usize>().prop_map(Edit::DeleteByte),
        1 => (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Edit::InsertByte(at, byte)),
    ]
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Outcome {
    Built,
    ErrorAtLine,
}

/// Parses and builds `text` and makes its first camera, then (with `bin`) bins that view: what
/// `fgc check` and the first frame of `fgc run` do with a scene file. Ok: the counts in range;
/// Err: what is wrong with the outcome.
fn load_and_bin(origin: &str, text: &str, bin: bool) -> Result<Outcome, String> {
    match load_scene(text, origin) {
        Ok(scene) => {
            let counts = [
                (limits::LIGHTS.max * 2, scene.lights.len()),
                (limits::DECALS.max * 2, scene.decals.len()),
                (limits::PROBES.max * 2, scene.probes.len()),
                (limits::EMITTERS.max, scene.emitters.len()),
                (limits::GLASS.max, scene.glass_panes.len()),
            ];
            for (max, count) in counts {
                if count > max as usize {
                    return Err(format!("{count} items built, more than {max}"));
                }
            }
            let camera = scene
                .camera_at(0.0, 16.0 / 9.0)
                .map_err(|e| format!("a scene that builds has no camera: {e}"))?;
            if bin {
                build_clusters(&camera, &scene.cluster_items(), &GridConfig::default());
            }
            Ok(Outcome::Built)
        }
        Err(SceneError::Parse {
            line,
            column,
            span,
            text: file,
            ..
        }) => {
            let lines = text.lines().count().max(1);
            if file.as_str() != text || line == 0 || line > lines + 1 || column == 0 {
                return Err(format!("error at {line}:{column} of a {lines}-line file"));
            }
            if span.start > span.end || span.end > text.len() {
                return Err(format!("span {span:?} outside the file"));
            }
            Ok(Outcome::ErrorAtLine)
        }
        Err(other) => Err(format!("an error without a line: {other}")),
    }
}

#[test]
fn edited_scenes_build_or_fail_at_a_line() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let scenes = shipped_scenes();
    let mut runner = TestRunner::new(Config {
        cases: 400,
        failure_persistence: None,
        ..Config::default()
    });
    let peak = std::cell::Cell::new(0);
    let built = std::cell::Cell::new(0);
    let strategy = (
        0..scenes.len(),
        prop::collection::vec(edit_strategy(), 1..4),
    );
    runner
        .run(&strategy, |(scene, edits)| {
            let (origin, text) = &scenes[scene];
            let edited = edits.iter().fold(text.clone(), |text, e| apply(&text, e));
            let (result, growth) = heap_growth(|| load_and_bin(origin, &edited, true));
            peak.set(peak.get().max(growth));
            match result {
                Ok(outcome) => built.set(built.get() + (outcome == Outcome::Built) as u32),
                Err(error) => prop_assert!(false, "{edits:?}: {error}"),
            }
            prop_assert!(
                growth <= HEAP_BOUND,
                "{edits:?}: the heap grew {growth} bytes"
            );
            Ok(())
        })
        .unwrap();
    println!(
        "400 edited scenes ({} built, the rest errors at a line): the heap grew at most {} KiB (bound {} MiB)",
        built.get(),
        peak.get() >> 10,
        HEAP_BOUND >> 20
    );
}

/// Every number of every shipped scene, replaced by each of [`NUMBERS`] in turn: the edits of the
/// issue, exhaustively (one number at a time, as a user edits). Not binned: the cluster build
/// of the unoptimised test profile would take most of a minute; the random edits bin.
#[test]
fn every_single_number_edit_builds_or_fails_at_its_line() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut cases = 0;
    let mut built = 0;
    let mut peak = 0;
    for (origin, text) in shipped_scenes() {
        for which in 0..numbers(&text).len() {
            for value in 0..NUMBERS.len() {
                let edit = Edit::Number { which, value };
                let edited = apply(&text, &edit);
                let (result, growth) = heap_growth(|| load_and_bin(&origin, &edited, false));
                match result {
                    Ok(outcome) => built += (outcome == Outcome::Built) as u32,
                    Err(error) => panic!("{origin}, {edit:?}: {error}"),
                }
                assert!(
                    growth <= HEAP_BOUND,
                    "{edit:?}: the heap grew {growth} bytes"
                );
                peak = peak.max(growth);
                cases += 1;
            }
        }
    }
    println!(
        "{cases} single-number edits ({built} built, the rest errors at a line): the heap grew at most {} KiB",
        peak >> 10
    );
}

/// The largest level the ranges allow stays inside the bound, so no edit can leave it.
#[test]
fn the_largest_scene_the_ranges_allow_fits_the_bound() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let largest = format!(
        "(name: \"largest\", camera: (fov_y_degrees: 74.0, near: 0.05, far: 500.0), procedural: Some((\
         rooms: {}, lights: {}, projector_percent: 25, decals: {}, probes: {}, moving_objects: {}, \
         pillars_per_room: {}, crates_per_room: {})))",
        limits::ROOMS.max,
        limits::PROCEDURAL_LIGHTS.max,
        limits::PROCEDURAL_DECALS.max,
        limits::PROCEDURAL_PROBES.max,
        limits::MOVING_OBJECTS.max,
        limits::PILLARS_PER_ROOM.max,
        limits::CRATES_PER_ROOM.max,
    );
    let (result, growth) = heap_growth(|| load_and_bin("largest.ron", &largest, true));
    result.unwrap();
    println!(
        "the largest scene: the heap grew {} KiB (bound {} MiB)",
        growth >> 10,
        HEAP_BOUND >> 20
    );
    assert!(growth <= HEAP_BOUND, "{growth}");
    let past = largest.replace("rooms: 64", "rooms: 65");
    let error = load_scene(&past, "largest.ron").unwrap_err();
    assert!(
        matches!(error, SceneError::Parse { line: 1, .. }),
        "{error}"
    );
}

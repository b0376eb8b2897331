//! Property tests on the parsers and on env configurations (issue 10, item
//! 4): mutated `.fis` text, mutated GPX documents and random env
//! configurations with random actions. Every case gives a result or a typed
//! error, never a panic or a hang, and every accepted result is finite.

use std::io::Write;

use proptest::prelude::*;
use proptest::sample::Index;
use serde_json::Value;

use velogym_core::course::CourseSpec;
use velogym_core::env::{Env, EnvConfig, ResetOptions, Task};
use velogym_core::fuzzy::{parse_fis, write_fis, FuzzySystem, FORCE_CONTROLLER_FIS, GEAR_SHIFTER_FIS};

/// Replacement numbers: non-finite, huge, tiny, negative, or not numbers.
const HOSTILE_NUMBERS: [&str; 16] = [
    "NaN",
    "nan",
    "inf",
    "-inf",
    "Infinity",
    "1e308",
    "-1e308",
    "1e309",
    "1e-320",
    "-0",
    "0",
    "-1",
    "-150",
    "99999999999999999999",
    "1.5.2",
    "",
];

/// Junk inserted as a whole line.
const JUNK_LINES: [&str; 14] = [
    "[System]",
    "[Input1]",
    "[Output1]",
    "[Rules]",
    "NumInputs=64",
    "NumInputs=1000000000000",
    "NumMFs=0",
    "NumRules=-1",
    "MF1='x':'gaussmf',[0 0]",
    "MF1='x':'nosuchmf',[1 2 3]",
    "Range=[1 -1]",
    "1 1, 1 (NaN) : 1",
    "= ' : [ ] ( ) ,",
    "\u{0}\u{feff}é",
];

/// One edit of a `.fis` text, applied to its lines.
#[derive(Clone, Debug)]
enum FisEdit {
    Drop(Index),
    Duplicate(Index),
    Swap(Index, Index),
    /// Replace the n-th number-like token of a line.
    Number(Index, Index, &'static str),
    /// Replace the n-th number-like token of a line by a random finite value.
    Scale(Index, Index, f64),
    Insert(Index, &'static str),
    Truncate(Index),
}

fn fis_edit() -> impl Strategy<Value = FisEdit> {
    prop_oneof![
        1 => any::<Index>().prop_map(FisEdit::Drop),
        1 => any::<Index>().prop_map(FisEdit::Duplicate),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| FisEdit::Swap(a, b)),
        3 => (any::<Index>(), any::<Index>(), prop::sample::select(HOSTILE_NUMBERS.to_vec()))
            .prop_map(|(l, n, v)| FisEdit::Number(l, n, v)),
        3 => (any::<Index>(), any::<Index>(), prop_oneof![-1e3..1e3f64, -1e12..1e12f64])
            .prop_map(|(l, n, v)| FisEdit::Scale(l, n, v)),
        1 => (any::<Index>(), prop::sample::select(JUNK_LINES.to_vec())).prop_map(|(l, j)| FisEdit::Insert(l, j)),
        1 => any::<Index>().prop_map(FisEdit::Truncate),
    ]
}

/// Byte ranges of the number-like tokens of `line` (digits, signs, dots, exponents).
fn number_tokens(line: &str) -> Vec<(usize, usize)> {
    let bytes = line.as_bytes();
    let mut tokens = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let starts = bytes[i].is_ascii_digit()
            || (bytes[i] == b'-' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts {
            let start = i;
            i += 1;
            while i < bytes.len()
                && (bytes[i].is_ascii_digit() || matches!(bytes[i], b'.' | b'e' | b'E' | b'-'))
            {
                i += 1;
            }
            tokens.push((start, i));
        } else {
            i += 1;
        }
    }
    tokens
}

fn replace_number(lines: &mut [String], line: Index, n: Index, value: &str) {
    if lines.is_empty() {
        return;
    }
    let l = line.index(lines.len());
    let tokens = number_tokens(&lines[l]);
    if tokens.is_empty() {
        return;
    }
    let (a, b) = tokens[n.index(tokens.len())];
    lines[l].replace_range(a..b, value);
}

fn apply_fis_edits(base: &str, edits: &[FisEdit]) -> String {
    let mut lines: Vec<String> = base.lines().map(str::to_owned).collect();
    let mut truncate_at = None;
    for edit in edits {
        let len = lines.len();
        match edit {
            FisEdit::Drop(i) if len > 0 => {
                lines.remove(i.index(len));
            }
            FisEdit::Duplicate(i) if len > 0 => {
                let k = i.index(len);
                lines.insert(k, lines[k].clone());
            }
            FisEdit::Swap(a, b) if len > 0 => lines.swap(a.index(len), b.index(len)),
            FisEdit::Number(l, n, v) => replace_number(&mut lines, *l, *n, v),
            FisEdit::Scale(l, n, v) => replace_number(&mut lines, *l, *n, &format!("{v}")),
            FisEdit::Insert(i, junk) => lines.insert(i.index(len + 1), (*junk).to_owned()),
            FisEdit::Truncate(i) => truncate_at = Some(*i),
            _ => {}
        }
    }
    let mut text = lines.join("\n");
    text.push('\n');
    if let Some(i) = truncate_at {
        let mut cut = i.index(text.len() + 1);
        while !text.is_char_boundary(cut) {
            cut -= 1;
        }
        text.truncate(cut);
    }
    text
}

/// An input value: inside the usual ranges, far outside, or huge.
fn fis_input() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -200.0..200.0f64,
        1 => -1e300..1e300f64,
        1 => prop::sample::select(vec![0.0, -0.0, f64::MAX, f64::MIN, f64::MIN_POSITIVE, 1e-300]),
    ]
}

/// A small valid GPX track point.
#[derive(Clone, Debug)]
struct TrackPoint {
    lat: String,
    lon: String,
    ele: Option<String>,
}

fn coordinate(center: f64, spread: f64) -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (-spread..spread).prop_map(move |d| format!("{}", center + d)),
        1 => prop::sample::select(vec![
            "NaN", "nan", "inf", "-inf", "1e308", "-1e308", "91", "-91", "181", "-181", "360", "0", "", "abc", "1e-320",
        ])
        .prop_map(str::to_owned),
        1 => (-1e12..1e12f64).prop_map(|v| format!("{v}")),
    ]
}

fn track_point() -> impl Strategy<Value = TrackPoint> {
    (-0.01..0.01f64, -0.01..0.01f64, 0.0..100.0f64).prop_map(|(dlat, dlon, ele)| TrackPoint {
        lat: format!("{}", 45.0 + dlat),
        lon: format!("{}", 7.0 + dlon),
        ele: Some(format!("{}", 300.0 + ele)),
    })
}

/// One change to a point: its latitude, longitude or elevation replaced
/// (the elevation possibly dropped).
fn point_mutation() -> impl Strategy<Value = (Index, usize, Option<String>)> {
    (
        any::<Index>(),
        0usize..3,
        prop_oneof![
            8 => coordinate(0.0, 1e3).prop_map(Some),
            1 => Just(None),
        ],
    )
}

fn gpx_document(points: &[TrackPoint], as_route: bool) -> String {
    let (open, close, tag) = if as_route {
        ("<rte>", "</rte>", "rtept")
    } else {
        ("<trk><trkseg>", "</trkseg></trk>", "trkpt")
    };
    let mut doc = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
         <gpx version=\"1.1\" creator=\"velogym-proptest\" xmlns=\"http://www.topografix.com/GPX/1/1\">\n",
    );
    doc.push_str(open);
    doc.push('\n');
    for p in points {
        doc.push_str(&format!("<{tag} lat=\"{}\" lon=\"{}\">", p.lat, p.lon));
        if let Some(ele) = &p.ele {
            doc.push_str(&format!("<ele>{ele}</ele>"));
        }
        doc.push_str(&format!("</{tag}>\n"));
    }
    doc.push_str(close);
    doc.push_str("\n</gpx>\n");
    doc
}

/// XML-ish junk spliced into a document.
const XML_JUNK: [&str; 12] = [
    "<",
    ">",
    "</gpx>",
    "<trkpt lat=\"45\" lon=\"7\">",
    "<ele>",
    "</ele>",
    "<!DOCTYPE gpx [<!ENTITY a \"aaaaaaaaaa\">]>",
    "&a;",
    "&amp;",
    "<![CDATA[",
    "\u{0}",
    "<trkseg></trkseg>",
];

fn check_gpx_bytes(bytes: &[u8], smoothing_m: f64) -> Result<(), TestCaseError> {
    let mut file = tempfile::Builder::new().suffix(".gpx").tempfile().unwrap();
    file.write_all(bytes).unwrap();
    file.flush().unwrap();
    let spec = CourseSpec::Gpx {
        path: file.path().to_owned(),
        smoothing_m,
    };
    match spec.build(None) {
        Ok(course) => {
            let length = course.length_m();
            prop_assert!(length.is_some_and(f64::is_finite), "length {length:?}");
            let length = length.unwrap();
            for k in 0..=8 {
                let s = length * f64::from(k) / 8.0;
                prop_assert!(course.grade(s, 0.0).is_finite(), "grade at {s}");
                prop_assert!(
                    course.elevation_m(s).is_some_and(f64::is_finite),
                    "elevation at {s}"
                );
            }
        }
        Err(e) => prop_assert!(!e.to_string().is_empty()),
    }
    Ok(())
}

/// A JSON leaf of the default config and where it is.
fn leaves(value: &Value, path: &mut Vec<String>, out: &mut Vec<(Vec<String>, Value)>) {
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                path.push(k.clone());
                leaves(v, path, out);
                path.pop();
            }
        }
        Value::Array(items) if items.iter().all(Value::is_number) && !items.is_empty() => {
            for (i, v) in items.iter().enumerate() {
                path.push(i.to_string());
                leaves(v, path, out);
                path.pop();
            }
        }
        other => out.push((path.clone(), other.clone())),
    }
}

fn set_at(value: &mut Value, path: &[String], new: Value) {
    let mut cur = value;
    for key in path {
        cur = match cur {
            Value::Object(map) => map.get_mut(key).unwrap(),
            Value::Array(items) => &mut items[key.parse::<usize>().unwrap()],
            _ => unreachable!(),
        };
    }
    *cur = new;
}

/// How a leaf is changed.
#[derive(Clone, Debug)]
enum Mutation {
    /// Multiply the default by a factor in [0, 3], mostly [0.5, 1.5] (mostly in range).
    Scale(f64),
    /// A value of any size and sign.
    Any(f64),
    /// A special value.
    Special(f64),
    /// An integer.
    Int(i64),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        6 => prop_oneof![0.5..1.5f64, 0.0..3.0f64].prop_map(Mutation::Scale),
        2 => prop_oneof![-1e3..1e3f64, -1e9..1e9f64].prop_map(Mutation::Any),
        1 => prop::sample::select(vec![0.0, -1.0, 1e308, -1e308, 1e-300, f64::MIN_POSITIVE, 1e6, 60.0, 1e-5])
            .prop_map(Mutation::Special),
        1 => prop_oneof![0..50i64, Just(-1i64), Just(i64::MAX), Just(1_000_000_001)].prop_map(Mutation::Int),
    ]
}

fn mutated_leaf(original: &Value, m: &Mutation) -> Value {
    let base = original.as_f64().unwrap_or(1.0);
    let integral = original.is_u64() || original.is_i64();
    match *m {
        Mutation::Scale(f) if integral => Value::from((base * f).round() as i64),
        Mutation::Scale(f) => Value::from(base * f),
        Mutation::Any(v) if integral => Value::from(v.round() as i64),
        Mutation::Any(v) | Mutation::Special(v) => Value::from(v),
        Mutation::Int(i) => Value::from(i),
    }
}

/// Fields set to a non-finite value after parsing (JSON has no NaN).
fn poison(config: &mut EnvConfig, which: usize, value: f64) {
    match which {
        0 => config.max_force_change = value,
        1 => config.reward.w_cadence = value,
        2 => config.reward.shift_cost = value,
        3 => config.reward.force_cost = value,
        4 => config.reward.w_power = Some(value),
        5 => config.sim.physics_step_s = value,
        6 => config.sim.control_period_s = value,
        7 => config.episode.stall_time_s = value,
        8 => config.randomization.wind.gust_sigma_mps[1] = value,
        9 => config.randomization.course.max_abs_grade = value,
        10 => config.randomization.rider_mass_kg[0] = value,
        11 => config.lookahead_m.push(value),
        _ => {}
    }
}

/// Physics steps a case may integrate in total (keeps every case short
/// whatever its control period and RK4 step).
const PHYSICS_STEP_BUDGET: usize = 20_000;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1024))]

    /// Mutated thesis `.fis` files: a system or a typed error; a system
    /// writes text that parses back to itself and evaluates to finite
    /// outputs (or a typed error) for finite inputs.
    #[test]
    fn fis_text_gives_a_system_or_a_typed_error(
        gear in any::<bool>(),
        edits in prop::collection::vec(fis_edit(), 0..5),
        inputs in prop::collection::vec(fis_input(), 0..4),
    ) {
        let base = if gear { GEAR_SHIFTER_FIS } else { FORCE_CONTROLLER_FIS };
        let text = apply_fis_edits(base, &edits);
        let spec = match parse_fis(&text) {
            Ok(spec) => spec,
            Err(e) => {
                prop_assert!(!e.to_string().is_empty());
                return Ok(());
            }
        };
        let written = write_fis(&spec);
        let reparsed = parse_fis(&written);
        prop_assert_eq!(reparsed.as_ref(), Ok(&spec), "round trip of\n{}", written);
        let fis = match FuzzySystem::new(spec) {
            Ok(fis) => fis,
            Err(e) => {
                prop_assert!(!e.to_string().is_empty());
                return Ok(());
            }
        };
        let mut x: Vec<f64> = inputs.iter().copied().cycle().take(fis.num_inputs()).collect();
        x.resize(fis.num_inputs(), 0.0);
        match fis.evaluate(&x) {
            Ok(eval) => prop_assert!(eval.outputs.iter().all(|v| v.is_finite()), "{:?} at {:?}", eval.outputs, x),
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
        // Wrong input counts are typed errors.
        prop_assert!(fis.evaluate(&x[..x.len().saturating_sub(1)]).is_err() || x.is_empty());
    }

    /// Arbitrary text, not built from `.fis` pieces.
    #[test]
    fn arbitrary_text_never_panics_the_fis_parser(text in "(\\PC|\n|\\[|\\]|=|'|:){0,300}") {
        let _ = FuzzySystem::from_fis_str(&text);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Mutated small GPX tracks and routes (odd coordinates, missing `ele`,
    /// duplicated points, truncation, junk): a course of finite grades and
    /// elevations, or a typed error.
    #[test]
    fn gpx_documents_give_a_course_or_a_typed_error(
        points in prop::collection::vec(track_point(), 0..10),
        point_mutations in prop::collection::vec(point_mutation(), 0..3),
        duplicate in prop::option::of(any::<Index>()),
        as_route in any::<bool>(),
        junk in prop_oneof![3 => Just(None), 1 => (any::<Index>(), prop::sample::select(XML_JUNK.to_vec())).prop_map(Some)],
        truncate in prop_oneof![3 => Just(None), 1 => any::<Index>().prop_map(Some)],
        smoothing_m in prop_oneof![Just(0.0), Just(50.0), 0.0..1e4f64, Just(1e9)],
    ) {
        let mut points = points;
        for (i, field, value) in point_mutations {
            if points.is_empty() {
                break;
            }
            let n = points.len();
            let p = &mut points[i.index(n)];
            match (field, value) {
                (0, Some(v)) => p.lat = v,
                (1, Some(v)) => p.lon = v,
                (_, v) => p.ele = v,
            }
        }
        if let Some(i) = duplicate {
            if !points.is_empty() {
                let k = i.index(points.len());
                points.insert(k, points[k].clone());
            }
        }
        let mut doc = gpx_document(&points, as_route).into_bytes();
        if let Some((i, text)) = junk {
            let at = i.index(doc.len() + 1);
            doc.splice(at..at, text.bytes());
        }
        if let Some(i) = truncate {
            doc.truncate(i.index(doc.len() + 1));
        }
        check_gpx_bytes(&doc, smoothing_m)?;
    }

    /// Random bytes, plain and XML-ish.
    #[test]
    fn random_bytes_give_a_typed_gpx_error(
        bytes in prop_oneof![
            prop::collection::vec(any::<u8>(), 0..200),
            "(<|>|/|gpx|trk|trkseg|trkpt|ele| lat=\"1\"| lon=\"2\"|=|\"|[a-z0-9.-]){0,60}".prop_map(String::into_bytes),
        ],
    ) {
        check_gpx_bytes(&bytes, 50.0)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Random configurations (every numeric field of the default config, in
    /// and far beyond its range; NaN and ±inf set directly) and random
    /// actions: `Env::new` gives an env or a typed error, and a valid env's
    /// steps give finite observations and rewards or a typed error, within a
    /// bounded number of physics steps.
    #[test]
    fn random_configs_give_finite_steps_or_typed_errors(
        task in prop::sample::select(vec![Task::Cadence, Task::Shift, Task::Ride]),
        mode in prop::sample::select(vec!["native", "box", "multi_discrete"]),
        harsh in any::<bool>(),
        normalize in any::<bool>(),
        lookahead in prop::collection::vec(prop_oneof![9 => 0.0..200.0f64, 1 => -10.0..20000.0f64], 0..4),
        mutations in prop::collection::vec((any::<Index>(), mutation()), 0..3),
        poisoned in prop_oneof![
            9 => Just(None),
            1 => (0usize..12, prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY])).prop_map(Some),
        ],
        seed in any::<u64>(),
        actions in prop::collection::vec(
            prop_oneof![
                6 => -1.0..1.0f64,
                2 => 0.0..5.0f64,
                1 => prop::sample::select(vec![f64::NAN, f64::INFINITY, -1e308, 1e308, 20.0]),
            ],
            1..64,
        ),
    ) {
        let mut base = EnvConfig::for_task(task);
        if harsh {
            base.randomization = velogym_core::env::RandomizationConfig::harsh();
        }
        let mut json = serde_json::to_value(&base).unwrap();
        json["action_mode"] = Value::from(mode);
        json["normalize"] = Value::from(normalize);
        json["lookahead_m"] = Value::from(lookahead);
        if let Some(w) = json["reward"].get_mut("w_power") {
            if w.is_null() {
                *w = Value::from(0.5);
            }
        }
        let mut all = Vec::new();
        leaves(&json, &mut Vec::new(), &mut all);
        all.retain(|(_, v)| v.is_number());
        for (index, m) in &mutations {
            let (path, original) = &all[index.index(all.len())];
            set_at(&mut json, path, mutated_leaf(original, m));
        }
        let text = json.to_string();
        let mut config = match EnvConfig::from_json(&text) {
            Ok(c) => c,
            Err(e) => {
                prop_assert!(!e.to_string().is_empty());
                return Ok(());
            }
        };
        if let Some((which, value)) = poisoned {
            poison(&mut config, which, value);
        }
        let mut env = match Env::new(config.clone()) {
            Ok(env) => env,
            Err(e) => {
                prop_assert!(!e.to_string().is_empty());
                return Ok(());
            }
        };
        prop_assert!(poisoned.is_none(), "a non-finite field was accepted: {poisoned:?}");
        let substeps = config.sim.substeps().unwrap();
        if let Err(e) = env.reset(Some(seed), &ResetOptions::default()) {
            prop_assert!(!e.to_string().is_empty());
            return Ok(());
        }
        let max_steps = (PHYSICS_STEP_BUDGET / substeps.max(1)).clamp(1, 300);
        let dim = env.action_dim();
        let obs_dim = env.observation_dim();
        let mut a = vec![0.0; dim];
        for step in 0..max_steps {
            for (k, slot) in a.iter_mut().enumerate() {
                *slot = actions[(step * dim + k) % actions.len()];
            }
            match env.step(&a) {
                Ok(r) => {
                    prop_assert!(r.reward.is_finite(), "reward {} at step {step} of {text}", r.reward);
                    let obs = env.observation().unwrap();
                    prop_assert_eq!(obs.len(), obs_dim);
                    prop_assert!(obs.iter().all(|x| x.is_finite()), "{obs:?} at step {step} of {text}");
                    if r.terminated || r.truncated {
                        prop_assert!(env.step(&a).is_err());
                        break;
                    }
                }
                Err(e) => {
                    prop_assert!(!e.to_string().is_empty());
                    if env.needs_reset() {
                        break;
                    }
                }
            }
        }
    }
}

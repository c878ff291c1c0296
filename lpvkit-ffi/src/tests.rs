//! The C ABI called as C would: null pointers, error messages and codes, the
//! flag layout, agreement with the Rust `Controller`, and an allocation-free
//! step (a counting global allocator, per thread).

use super::*;
use std::ffi::CString;

use lpv_model::{Design, LpvModel};
use lpv_runtime::reference_gains::{reference_gains, ReferenceOptions};
use lpv_runtime::StepFlags;
use lpv_synth::export::controller_file;

#[path = "../../bench-support/counting_alloc.rs"]
mod counting_alloc;
#[path = "../../fuzz/fuzz_targets/controller_body.rs"]
mod fuzz_controller;
use counting_alloc::allocations;

/// The text of the head design's controller.json (reference gains: the
/// runtime's data, no LMI solve).
fn head_json() -> String {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let design = Design::from_file(format!("{root}/designs/tiago_head.toml")).unwrap();
    let lpv = LpvModel::from_design(&design).unwrap();
    let gains = reference_gains(&design, &lpv, &ReferenceOptions::default()).unwrap();
    let urdf = std::fs::read_to_string(&design.robot.urdf).unwrap();
    let spec = controller_file(&gains, &lpv, &urdf, &design.robot.urdf_as_written).unwrap();
    spec.to_json_string().unwrap()
}

/// A directory of its own holding `controller.json` (the head's), removed
/// on drop.
struct Fixture {
    dir: std::path::PathBuf,
    path: CString,
    text: String,
}

impl Fixture {
    fn new(tag: &str) -> Fixture {
        let dir = std::env::temp_dir().join(format!("lpvkit-ffi-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let text = head_json();
        let file = dir.join("controller.json");
        std::fs::write(&file, &text).unwrap();
        let path = CString::new(file.to_str().unwrap()).unwrap();
        Fixture { dir, path, text }
    }

    fn open(&self) -> *mut lpvkit_controller {
        let mut err = [0 as c_char; 256];
        // SAFETY: a NUL-terminated path and a buffer of its length.
        let c = unsafe { lpvkit_controller_open(self.path.as_ptr(), err.as_mut_ptr(), err.len()) };
        assert!(!c.is_null(), "{}", message(&err));
        c
    }
}

impl Drop for Fixture {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn message(err: &[c_char]) -> String {
    // SAFETY: the library NUL-terminates what it writes; the tests zero the
    // buffer first.
    unsafe { CStr::from_ptr(err.as_ptr()) }
        .to_string_lossy()
        .into_owned()
}

fn measurement(k: usize) -> [f64; 3] {
    let t = k as f64 * 0.01;
    match k {
        60..=62 => [f64::NAN, 0.1, 0.0],
        _ => [
            0.3 * (2.0 * t).cos(),
            0.5 * (0.7 * t).sin(),
            0.2 * (1.3 * t).sin(),
        ],
    }
}

#[test]
fn steps_exactly_as_the_rust_controller_and_maps_the_flags() {
    let fx = Fixture::new("agree");
    let c = fx.open();
    let (mut n_y, mut n_ref, mut n_u) = (0, 0, 0);
    // SAFETY: a live handle and three writable integers.
    assert_eq!(
        unsafe { lpvkit_controller_dims(c, &mut n_y, &mut n_ref, &mut n_u) },
        LPVKIT_OK
    );
    assert_eq!((n_y, n_ref, n_u), (3, 2, 2));
    let mut rust = Controller::from_json_str(&fx.text).unwrap();
    let q0 = [0.2, -0.3];
    rust.reset(&q0).unwrap();
    // SAFETY: `q0` has n_u entries.
    assert_eq!(
        unsafe { lpvkit_controller_reset(c, q0.as_ptr()) },
        LPVKIT_OK
    );
    let (mut tau, mut want) = ([0.0; 2], [0.0; 2]);
    let mut flags = 0u32;
    let mut seen = 0u32;
    for k in 0..200 {
        let y = measurement(k);
        let r = [0.9 * (0.02 * k as f64).sin(), 0.6];
        // SAFETY: arrays of the handle's dimensions.
        let rc = unsafe {
            lpvkit_controller_step(c, y.as_ptr(), r.as_ptr(), tau.as_mut_ptr(), &mut flags)
        };
        assert_eq!(rc, LPVKIT_OK, "step {k}");
        let f = rust.step(&y, &r, &mut want).unwrap();
        assert_eq!(tau, want, "step {k}");
        assert_eq!(flags, f.c_word(2), "step {k}");
        assert_eq!(flags & LPVKIT_FLAG_FAULT != 0, f.fault(), "step {k}");
        for i in 0..2 {
            assert_eq!(
                flags & (1 << (LPVKIT_FLAG_SATURATED_SHIFT + i as u32)) != 0,
                f.saturated(i)
            );
        }
        seen |= flags;
    }
    // The run exercised the fault, the recovery and saturation bits.
    assert!(seen & LPVKIT_FLAG_FAULT != 0 && seen & LPVKIT_FLAG_RECOVERED != 0);
    assert!(seen & LPVKIT_FLAG_SATURATED != 0, "flags seen {seen:#x}");
    // SAFETY: the handle from open, not used again.
    unsafe { lpvkit_controller_free(c) };
}

#[test]
fn the_step_allocates_nothing() {
    let fx = Fixture::new("alloc");
    let c = fx.open();
    let q0 = [0.1, 0.1];
    // SAFETY: `q0` has n_u entries.
    assert_eq!(
        unsafe { lpvkit_controller_reset(c, q0.as_ptr()) },
        LPVKIT_OK
    );
    let (mut tau, mut flags) = ([0.0; 2], 0u32);
    let before = allocations();
    for k in 0..300 {
        let y = measurement(k);
        let r = [0.5, -0.4];
        // SAFETY: arrays of the handle's dimensions.
        let rc = unsafe {
            lpvkit_controller_step(c, y.as_ptr(), r.as_ptr(), tau.as_mut_ptr(), &mut flags)
        };
        assert_eq!(rc, LPVKIT_OK);
    }
    // SAFETY: as above.
    assert_eq!(
        unsafe { lpvkit_controller_reset(c, q0.as_ptr()) },
        LPVKIT_OK
    );
    assert_eq!(
        allocations() - before,
        0,
        "allocations in 300 steps and a reset"
    );
    // The counter counts: opening a controller allocates.
    let d = fx.open();
    assert!(allocations() > before);
    // SAFETY: handles from open, not used again.
    unsafe {
        lpvkit_controller_free(c);
        lpvkit_controller_free(d);
    }
}

#[test]
fn null_pointers_are_rejected() {
    let fx = Fixture::new("null");
    let c = fx.open();
    let (y, r, q0) = ([0.0; 3], [0.0; 2], [0.0; 2]);
    let mut tau = [7.0; 2];
    let mut flags = 9u32;
    let mut n = 0usize;
    let null = std::ptr::null_mut::<lpvkit_controller>();
    let mut err = [0 as c_char; 128];
    // SAFETY: every call below passes valid pointers or NULL, which the ABI
    // rejects before reading.
    unsafe {
        assert!(lpvkit_controller_open(std::ptr::null(), err.as_mut_ptr(), err.len()).is_null());
        assert!(message(&err).contains("path is NULL"), "{}", message(&err));
        assert!(lpvkit_controller_open(std::ptr::null(), std::ptr::null_mut(), 0).is_null());
        assert_eq!(
            lpvkit_controller_dims(null, &mut n, &mut n, &mut n),
            LPVKIT_ERR_NULL
        );
        assert_eq!(
            lpvkit_controller_dims(c, std::ptr::null_mut(), &mut n, &mut n),
            LPVKIT_ERR_NULL
        );
        assert_eq!(lpvkit_controller_reset(null, q0.as_ptr()), LPVKIT_ERR_NULL);
        assert_eq!(
            lpvkit_controller_reset(c, std::ptr::null()),
            LPVKIT_ERR_NULL
        );
        assert_eq!(lpvkit_controller_reset(c, q0.as_ptr()), LPVKIT_OK);
        let s = |c, y: *const f64, r: *const f64, t: *mut f64, f: *mut u32| {
            lpvkit_controller_step(c, y, r, t, f)
        };
        assert_eq!(
            s(null, y.as_ptr(), r.as_ptr(), tau.as_mut_ptr(), &mut flags),
            LPVKIT_ERR_NULL
        );
        assert_eq!(
            s(
                c,
                std::ptr::null(),
                r.as_ptr(),
                tau.as_mut_ptr(),
                &mut flags
            ),
            LPVKIT_ERR_NULL
        );
        assert_eq!(
            s(
                c,
                y.as_ptr(),
                std::ptr::null(),
                tau.as_mut_ptr(),
                &mut flags
            ),
            LPVKIT_ERR_NULL
        );
        assert_eq!(
            s(c, y.as_ptr(), r.as_ptr(), std::ptr::null_mut(), &mut flags),
            LPVKIT_ERR_NULL
        );
        assert_eq!(
            s(
                c,
                y.as_ptr(),
                r.as_ptr(),
                tau.as_mut_ptr(),
                std::ptr::null_mut()
            ),
            LPVKIT_ERR_NULL
        );
        // Nothing was written by the refused calls.
        assert_eq!((tau, flags, n), ([7.0; 2], 9, 0));
        lpvkit_controller_free(null);
        lpvkit_controller_free(c);
    }
}

#[test]
fn open_errors_name_the_file_and_the_key_and_fit_the_buffer() {
    let fx = Fixture::new("errors");
    let missing = CString::new(fx.dir.join("nope/controller.json").to_str().unwrap()).unwrap();
    let mut err = [0 as c_char; 512];
    // SAFETY: NUL-terminated path, buffer of its length.
    let c = unsafe { lpvkit_controller_open(missing.as_ptr(), err.as_mut_ptr(), err.len()) };
    assert!(c.is_null());
    assert!(message(&err).contains("nope"), "{}", message(&err));

    let mut v: serde_json::Value = serde_json::from_str(&fx.text).unwrap();
    v["format_version"] = 99.into();
    let bad = fx.dir.join("bad.json");
    std::fs::write(&bad, serde_json::to_string(&v).unwrap()).unwrap();
    let bad = CString::new(bad.to_str().unwrap()).unwrap();
    // SAFETY: as above.
    let c = unsafe { lpvkit_controller_open(bad.as_ptr(), err.as_mut_ptr(), err.len()) };
    assert!(c.is_null());
    let m = message(&err);
    assert!(
        m.contains("format_version") && m.contains("bad.json"),
        "{m}"
    );

    // Truncated to the buffer, NUL-terminated; a zero-length buffer is untouched.
    let mut small = [b'x' as c_char; 8];
    // SAFETY: as above, with the buffer's length.
    let c = unsafe { lpvkit_controller_open(bad.as_ptr(), small.as_mut_ptr(), small.len()) };
    assert!(c.is_null());
    assert_eq!(small[7], 0);
    assert_eq!(message(&small).len(), 7);
    let mut none = [b'x' as c_char; 4];
    // SAFETY: err_len 0: nothing may be written.
    let c = unsafe { lpvkit_controller_open(bad.as_ptr(), none.as_mut_ptr(), 0) };
    assert!(c.is_null());
    assert_eq!(none, [b'x' as c_char; 4]);
}

#[test]
fn step_before_reset_and_a_bad_q0_are_refused() {
    let fx = Fixture::new("state");
    let c = fx.open();
    let (y, r) = ([0.0; 3], [0.0; 2]);
    let mut tau = [7.0; 2];
    let mut flags = 9u32;
    // SAFETY: a live handle and arrays of its dimensions.
    unsafe {
        let rc = lpvkit_controller_step(c, y.as_ptr(), r.as_ptr(), tau.as_mut_ptr(), &mut flags);
        assert_eq!(rc, LPVKIT_ERR_STATE);
        assert_eq!((tau, flags), ([7.0; 2], 9));
        let bad = [0.0, f64::NAN];
        assert_eq!(
            lpvkit_controller_reset(c, bad.as_ptr()),
            LPVKIT_ERR_BAD_INPUT
        );
        let rc = lpvkit_controller_step(c, y.as_ptr(), r.as_ptr(), tau.as_mut_ptr(), &mut flags);
        assert_eq!(
            rc, LPVKIT_ERR_STATE,
            "a refused reset leaves the handle unready"
        );
        assert_eq!(lpvkit_controller_reset(c, [0.0, 0.0].as_ptr()), LPVKIT_OK);
        let rc = lpvkit_controller_step(c, y.as_ptr(), r.as_ptr(), tau.as_mut_ptr(), &mut flags);
        assert_eq!(rc, LPVKIT_OK);
        assert!(tau.iter().all(|t| t.is_finite()));
        lpvkit_controller_free(c);
    }
}

#[test]
fn version_is_the_crate_version() {
    // SAFETY: a static NUL-terminated string.
    let v = unsafe { CStr::from_ptr(lpvkit_version()) };
    assert_eq!(v.to_str().unwrap(), env!("CARGO_PKG_VERSION"));
}

#[test]
fn flag_layout_keeps_the_runtime_event_bits() {
    // The header's constants are the runtime's C flag word
    // (`StepFlags::c_word`, one definition for this ABI and Python).
    let events = [
        (StepFlags::FAULT, LPVKIT_FLAG_FAULT),
        (StepFlags::PHI_CLAMPED, LPVKIT_FLAG_PHI_CLAMPED),
        (StepFlags::PSI_CLAMPED, LPVKIT_FLAG_PSI_CLAMPED),
        (StepFlags::RECOVERED, LPVKIT_FLAG_RECOVERED),
        (StepFlags::HARD_STOP, LPVKIT_FLAG_HARD_STOP),
        (StepFlags::ESTIMATE_CLAMPED, LPVKIT_FLAG_ESTIMATE_CLAMPED),
        (StepFlags::TIMING, LPVKIT_FLAG_TIMING),
        (StepFlags::RINGING, LPVKIT_FLAG_RINGING),
    ];
    for (f, bit) in events {
        assert_eq!(u64::from(bit), f.bits(), "the C bit of {f:?}");
        assert_eq!(f.c_word(2), bit);
    }
    assert_eq!(LPVKIT_FLAG_SATURATED, StepFlags::C_SATURATED);
    assert_eq!(LPVKIT_FLAG_SATURATED_SHIFT, StepFlags::C_SATURATED_SHIFT);
    let mut f = StepFlags::saturated_joint(1);
    f.insert(StepFlags::FAULT);
    assert_eq!(
        f.c_word(2),
        LPVKIT_FLAG_FAULT | LPVKIT_FLAG_SATURATED | 1 << (LPVKIT_FLAG_SATURATED_SHIFT + 1)
    );
    // A joint past the 16 with their own bit sets the summary bit only.
    assert_eq!(
        StepFlags::saturated_joint(20).c_word(24),
        LPVKIT_FLAG_SATURATED
    );
}

/// The `controller` fuzz target's body (fuzz/fuzz_targets/controller_body.rs)
/// on stable Rust: over the head's controller.json and mutations of it
/// (truncations, flipped bytes, numbers made huge, NaN-like or negative,
/// keys renamed). Nothing may panic; the unmutated file must load and step.
#[test]
fn fuzz_body_survives_mutations_of_the_head_controller() {
    let text = head_json();
    assert!(lpv_runtime::Controller::from_json_str(&text).is_ok());
    fuzz_controller::run(text.as_bytes());
    let bytes = text.as_bytes();
    let mut inputs: Vec<Vec<u8>> = Vec::new();
    for frac in [0.0, 0.1, 0.5, 0.9, 0.999] {
        inputs.push(bytes[..(bytes.len() as f64 * frac) as usize].to_vec());
    }
    for (k, pos) in (0..bytes.len()).step_by(bytes.len() / 97 + 1).enumerate() {
        let mut m = bytes.to_vec();
        m[pos] = [b'9', b'-', b'e', b'"', b'}', b',', 0xff][k % 7];
        inputs.push(m);
    }
    for (from, to) in [
        ("0.01", "1e400"),
        ("0.01", "-0.01"),
        ("\"ts\"", "\"tz\""),
        ("[", "[1e308,"),
        ("6.0", "0.0"),
        ("6.0", "-6.0"),
        ("1.0", "NaN"),
    ] {
        inputs.push(text.replacen(from, to, 1).into_bytes());
        inputs.push(text.replace(from, to).into_bytes());
    }
    let accepted = inputs
        .iter()
        .filter(|m| {
            fuzz_controller::run(m);
            std::str::from_utf8(m).is_ok_and(|t| lpv_runtime::Controller::from_json_str(t).is_ok())
        })
        .count();
    // Some mutations must be rejected (a truncated file), some accepted (a
    // changed digit): both paths of the body ran.
    assert!(
        accepted > 0 && accepted < inputs.len(),
        "{accepted} of {}",
        inputs.len()
    );
}

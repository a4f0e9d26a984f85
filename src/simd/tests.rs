//! Every kind's lanes against the portable ones, op by op and bit for bit, at both widths.

use super::portable::{BitMask, Floats};
use super::*;

/// Operands for comparing lane kinds op by op: signs, zeros, infinities, tiny values.
const SAMPLE_A: [f32; 16] = [
    0.5,
    -1.25,
    3.0,
    f32::INFINITY,
    -0.0,
    1e-30,
    7.5,
    -2.5,
    100.25,
    -0.001,
    f32::NEG_INFINITY,
    2.0,
    0.0,
    -7.0,
    1e10,
    0.3,
];
const SAMPLE_B: [f32; 16] = [
    2.0, -1.25, -3.5, 1.0, 0.0, 4.0, -7.5, 0.25, -100.25, 0.5, 3.0, 2.0, -0.0, -7.5, 1e-10, 0.3,
];

/// Bits, but any NaN as one: the payload of `0 / 0` is the CPU's (or the constant
/// folder's) choice, not arithmetic.
fn bits(v: &[f32]) -> Vec<u32> {
    v.iter()
        .map(|x| if x.is_nan() { u32::MAX } else { x.to_bits() })
        .collect()
}

/// Runs every lane op on `L` and on the portable lanes of its width and compares the bits.
#[inline(always)]
fn ops_match_portable<L: Lanes, const N: usize>(a: [f32; N], b: [f32; N], words: &[u32]) {
    let (pa, pb) = (Floats(a), Floats(b));
    let from = |v: [f32; N]| {
        let mut x = L::zero().to_array();
        x.as_mut().copy_from_slice(&v);
        L::from_array(x)
    };
    let (xa, xb) = (from(a), from(b));
    let same = |p: Floats<N>, x: L| assert_eq!(bits(&p.0), bits(x.to_array().as_ref()));
    assert_eq!(L::N, N);
    same(pa + pb, xa + xb);
    same(pa - pb, xa - xb);
    same(pa * pb, xa * xb);
    same(pa / pb, xa / xb);
    same(-pa, -xa);
    same(pa.abs().sqrt(), xa.abs().sqrt());
    same(pa.floor(), xa.floor());
    same(pa.min(pb), xa.min(xb));
    same(pa.max(pb), xa.max(xb));
    same(pa.copysign(pb), xa.copysign(xb));
    same(
        pa.step_ulps(Floats::splat(0.7)),
        xa.step_ulps(L::splat(0.7)),
    );
    same(
        pa.step_ulps(Floats::splat(-0.3)),
        xa.step_ulps(L::splat(-0.3)),
    );
    assert_eq!(pa.lt(pb).bits(), xa.lt(xb).bits());
    assert_eq!(pa.le(pb).bits(), xa.le(xb).bits());
    assert_eq!(pa.gt(pb).bits(), xa.gt(xb).bits());
    assert_eq!(pa.ge(pb).bits(), xa.ge(xb).bits());
    assert_eq!(pa.ne(pb).bits(), xa.ne(xb).bits());
    let nan = from([f32::NAN; N]);
    assert_eq!(
        nan.ne(xa).bits(),
        ((1u64 << N) - 1) as u32,
        "!= is true for NaN"
    );
    let pattern = 0b1100_0011_1010_0110u32 & ((1u64 << N) - 1) as u32;
    let m = L::Mask::from_bits(pattern);
    assert_eq!(m.bits(), pattern);
    assert_eq!((!m).bits(), !pattern & ((1u64 << N) - 1) as u32);
    assert_eq!(
        m.and_not(L::Mask::from_bits(0x0f0f)).bits(),
        pattern & !0x0f0f
    );
    same(
        Floats::select(BitMask::from_bits(pattern), pa, pb),
        L::select(m, xa, xb),
    );
    // Prefix loads (on AVX2 a plain load and a mask from eight words on, a masked load
    // for shorter slices): the words' floats in the first lanes, zeros after, whatever
    // follows the slice (here NaN and denormal bits, which must not leak in).
    for start in 0..=words.len() {
        let w = &words[start..];
        for n in 0..=N + 1 {
            let got = L::load_prefix(w, n).to_array();
            let want: Vec<u32> = (0..N)
                .map(|i| if i < n.min(w.len()) { w[i] } else { 0 })
                .collect();
            let got: Vec<u32> = got.as_ref().iter().map(|x| x.to_bits()).collect();
            assert_eq!(got, want, "start {start}, n = {n}");
        }
    }
}

/// The op comparison at both widths, for whichever instruction set runs it.
struct OpsMatch;

impl Kernel for OpsMatch {
    type Output = LaneKind;
    #[inline(always)]
    fn run<S: Isa>(self, _: S) -> LaneKind {
        let words: Vec<u32> = SAMPLE_A
            .iter()
            .map(|x| x.to_bits())
            .chain([f32::NAN.to_bits(), 1, 2, 3, 4, 5, 6, 7])
            .collect();
        let a8: [f32; 8] = std::array::from_fn(|i| SAMPLE_A[i + 3]);
        let b8: [f32; 8] = std::array::from_fn(|i| SAMPLE_B[i + 5]);
        ops_match_portable::<S::F8, 8>(a8, b8, &words);
        ops_match_portable::<S::F16, 16>(SAMPLE_A, SAMPLE_B, &words);
        S::KIND
    }
}

#[test]
fn every_kind_matches_the_portable_lanes() {
    for kind in LaneKind::ALL {
        match Cpu::new(kind) {
            Some(cpu) => assert_eq!(cpu.run(OpsMatch), kind),
            None => eprintln!("note: no {} here, its lanes not tested", kind.name()),
        }
    }
}

#[test]
fn portable_lanes_compute_what_they_say() {
    let a = Floats([1.0, -2.0, 3.0, -0.0, 5.0, 6.5, -7.0, 8.0]);
    let b = Floats([2.0, -2.0, 1.0, 0.0, -5.0, 6.0, 7.0, 9.0]);
    assert_eq!((a + b).0[2], 4.0);
    assert_eq!((a - b).0[4], 10.0);
    assert_eq!((a * b).0[7], 72.0);
    assert_eq!(a.min(b).0[6], -7.0);
    assert_eq!(a.max(b).0[6], 7.0);
    assert_eq!(a.abs().0[1], 2.0);
    assert_eq!(a.copysign(b).0[4], -5.0);
    assert_eq!(a.le(b).bits(), 0b1100_1011);
    assert_eq!(a.lt(b).bits(), 0b1100_0001);
    assert_eq!(a.ne(b).bits(), 0b1111_0101);
    assert_eq!((Floats::<8>::splat(1.0) / Floats::splat(4.0)).0[3], 0.25);
    assert_eq!(
        Floats::<8>::load_prefix(&[1.0f32.to_bits(), 2.0f32.to_bits()], 9).0[..3],
        [1.0, 2.0, 0.0]
    );
}

#[test]
fn offset_matches_the_scalar_function_bit_for_bit() {
    let pts = [
        Vec3::new(0.3, 1.0, -0.7),
        Vec3::new(0.01, -0.02, 1e-5),
        Vec3::new(-300.0, 2.5, 1e4),
        Vec3::new(1.0, 0.0, -0.0),
    ];
    let n = Vec3::new(0.2, -1.0, 0.1);
    let lanes = |f: fn(Vec3) -> f32| Floats::<16>(std::array::from_fn(|i| f(pts[i % pts.len()])));
    let p = V3::new(lanes(|v| v.x), lanes(|v| v.y), lanes(|v| v.z));
    for scale in [1.0, 1e-3, 250.0] {
        let q = offset_origin(p, V3::<Floats<16>>::splat(n), scale);
        for i in 0..16 {
            let want = crate::math::offset_origin(pts[i % pts.len()], n, scale);
            let got = q.lane(i).to_array().map(f32::to_bits);
            assert_eq!(got, want.to_array().map(f32::to_bits), "scale {scale}");
        }
    }
}

#[test]
fn masks_and_select() {
    let mut v = [9.0; 16];
    v[..8].copy_from_slice(&[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, f32::NAN]);
    v[15] = -1.0;
    let a = Floats::from_array(v);
    let m = a.lt(Floats::splat(3.0));
    assert_eq!(m.bits(), 0b0000_0111 | 1 << 15);
    assert_eq!(a.ne(a).bits(), 0b1000_0000);
    let s = Floats::select(m, Floats::splat(-1.0), a);
    assert_eq!(s.0[..4], [-1.0, -1.0, -1.0, 3.0]);
    assert!(!m.all() && m.any() && BitMask::<16>::from_bits(0xffff).all());
    assert!(!BitMask::<16>::from_bits(0xfffe).all());
    assert!(BitMask::<8>::from_bits(0xff).all() && (!BitMask::<8>::from_bits(0)).all());
    assert_eq!((!BitMask::<8>::from_bits(0x0f)).bits(), 0xf0);
}

#[test]
fn the_cpu_runs_at_most_the_kind_asked_for() {
    assert_eq!(Cpu::at_most(LaneKind::Portable), Cpu::PORTABLE);
    assert_eq!(Cpu::new(LaneKind::Portable), Some(Cpu::PORTABLE));
    let best = Cpu::best().kind();
    assert!(best.available());
    assert_eq!(LaneKind::best(), best);
    for kind in LaneKind::ALL {
        let got = Cpu::at_most(kind).kind();
        assert!(got <= kind && got.available(), "{kind:?} gave {got:?}");
        assert_eq!(Cpu::new(kind).is_some(), kind.available());
    }
}

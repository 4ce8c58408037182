//! `MuscleSet::step` performs no heap allocation once warmed up (counting global allocator).

use rapier_muscles::arm::{preset, Rig};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count_allocations(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    f();
    COUNTING.store(false, Ordering::SeqCst);
    ALLOCATIONS.load(Ordering::SeqCst) - before
}

/// Rapier's own cost of touching one body mutably after a physics step: it hands its list of
/// modified bodies to the pipeline each step (`mem::take`), so the first `get_mut` of a step
/// allocates a new list. Any force applied through Rapier's public API pays this.
fn rapier_baseline(rig: &mut Rig) -> usize {
    let body = rig.body("base").unwrap();
    rig.world.step();
    count_allocations(|| {
        let _ = rig.world.bodies.get_mut(body);
    })
}

#[test]
fn muscle_steps_allocate_nothing_of_their_own_once_warmed_up() {
    for arm in ["one-dof", "two-dof", "two-dof-biarticular"] {
        let mut rig = Rig::from_spec(&preset(arm).unwrap()).unwrap();
        let activations: Vec<_> = (0..rig.muscle_handles().len())
            .map(|i| if i % 2 == 0 { 0.8 } else { 0.1 })
            .collect();
        rig.set_activations(&activations).unwrap();
        for _ in 0..5 {
            rig.step().unwrap();
        }
        let baseline = rapier_baseline(&mut rig);
        assert!(baseline <= 1, "Rapier's get_mut allocated {baseline} times");
        let dt = rig.dt_secs();
        // In motion: forces change every step; no allocation beyond Rapier's own list.
        for step in 0..500 {
            let count = count_allocations(|| {
                rig.muscles
                    .step(dt, &mut rig.world.bodies, &mut rig.world.multibody_joints)
                    .unwrap();
            });
            assert!(
                count <= baseline,
                "{arm} step {step}: {count} allocations (Rapier's baseline {baseline})"
            );
            rig.world.step();
        }
        // Idle muscles (zero activation, slack at the balanced pose): their force does not
        // change, the bodies are not touched, and nothing is allocated at all.
        rig.reset().unwrap();
        for _ in 0..3 {
            rig.step().unwrap();
        }
        let mut zero_steps = 0;
        for _ in 0..200 {
            let count = count_allocations(|| {
                rig.muscles
                    .step(dt, &mut rig.world.bodies, &mut rig.world.multibody_joints)
                    .unwrap();
            });
            if count == 0 {
                zero_steps += 1;
            }
            rig.world.step();
        }
        assert_eq!(zero_steps, 200, "{arm}: idle steps allocated");
    }
}

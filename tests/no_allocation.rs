//! `MuscleSet::step` performs no heap allocation once warmed up (counting global allocator).

use rapier_muscles::arm::{preset, Rig, GROUND};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

// Per thread: the test harness's own thread may allocate while a test measures (a global flag
// once counted such an allocation against the muscle step, in one run of many).
thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn note_allocation() {
    // `try_with`: never panic inside the allocator, even while the thread is being torn down.
    if COUNTING.try_with(Cell::get).unwrap_or(false) {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_allocation();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The heap allocations `f` makes on this thread.
fn count_allocations(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.with(Cell::get) - before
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
    let mut specs: Vec<_> = ["one-dof", "two-dof", "two-dof-biarticular"]
        .iter()
        .map(|arm| preset(arm).unwrap())
        .collect();
    let mut mujoco = preset("two-dof")
        .unwrap()
        .with_mujoco_muscles(1.0, [0.65, 0.95]);
    mujoco.name = "two-dof with MuJoCo muscles".into();
    specs.push(mujoco);
    for spec in &specs {
        let arm = &spec.name;
        let mut rig = Rig::from_spec(spec).unwrap();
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

/// The heap allocations of each of `steps` muscle steps (with a physics step after each).
fn allocations_per_step(rig: &mut Rig, steps: usize) -> Vec<usize> {
    let dt = rig.dt_secs();
    (0..steps)
        .map(|_| {
            let count = count_allocations(|| {
                rig.muscles
                    .step(dt, &mut rig.world.bodies, &mut rig.world.multibody_joints)
                    .unwrap();
            });
            rig.world.step();
            count
        })
        .collect()
}

/// After an edit of the world or of the set, the next step makes a new joint plan (which may
/// allocate); from then on the plan holds and the steps allocate nothing of their own again. A
/// plan that did not match the edited world would be made again at every step.
#[test]
fn after_an_edit_the_new_joint_plan_holds() {
    use rapier_muscles::actuation::ForceChannel;
    use rapier_muscles::rapier::dynamics::RigidBodyType;
    let mut rig = Rig::from_spec(&preset("two-dof").unwrap()).unwrap();
    rig.set_activations(&[0.8, 0.1, 0.1, 0.8]).unwrap();
    for _ in 0..5 {
        rig.step().unwrap();
    }
    let baseline = rapier_baseline(&mut rig);
    // Rapier requires every link but the root to be dynamic; the root may be anything.
    fn set_root_type(rig: &mut Rig, body_type: RigidBodyType) {
        let ground = rig.body(GROUND).unwrap();
        rig.world
            .bodies
            .get_mut(ground)
            .unwrap()
            .set_body_type(body_type, true);
    }
    type Edit = (&'static str, fn(&mut Rig));
    let edits: [Edit; 4] = [
        ("root made dynamic (a free-floating arm)", |rig| {
            set_root_type(rig, RigidBodyType::Dynamic);
        }),
        ("root fixed again", |rig| {
            set_root_type(rig, RigidBodyType::Fixed);
        }),
        ("body-force channel", |rig| {
            rig.muscles.set_force_channel(ForceChannel::BodyForces);
        }),
        ("joint channel again", |rig| {
            rig.muscles.set_force_channel(ForceChannel::Joints);
        }),
    ];
    for (edit, apply) in edits {
        apply(&mut rig);
        allocations_per_step(&mut rig, 2);
        let counts = allocations_per_step(&mut rig, 100);
        assert!(
            counts.iter().all(|&n| n <= baseline),
            "after {edit}: allocations per step {counts:?} (Rapier's baseline {baseline})"
        );
    }
}

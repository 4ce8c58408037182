use rapier_muscles::actuation::Coupling;
use rapier_muscles::arm::{two_dof, GameArmBuilder, JointKind};
use rapier_muscles::math::Real;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;

fn main() {
    for kind in [JointKind::Impulse, JointKind::Multibody] {
        for iters in [4usize, 1] {
            for coupling in [Coupling::Explicit, Coupling::Implicit] {
                let mut spec = two_dof();
                for b in &mut spec.bodies { b.mass_kg = 0.96; }
                let mut world = PhysicsWorld::new();
                world.integration_parameters.num_solver_iterations = iters;
                let mut muscles = MuscleSet::new();
                muscles.set_coupling(coupling);
                let arm = GameArmBuilder::new(spec).joint_kind(kind).build(&mut world, &mut muscles).unwrap();
                for (h, a) in arm.muscles.iter().zip([0.8, 0.2, 0.3, 0.6]) {
                    muscles.set_activation(*h, a * 100.0).unwrap();
                }
                let dt = world.integration_parameters.dt;
                let steps = (30.0 / dt) as usize;
                let mut max_w: Real = 0.0;
                let mut max_t: Real = 0.0;
                let mut max_rate: Real = 0.0;
                let mut prev = [0.0; 2];
                for s in 0..steps {
                    muscles.step_world(&mut world).unwrap();
                    world.step();
                    let now = [world.bodies[arm.bodies[0]].rotation().angle(), world.bodies[arm.bodies[1]].rotation().angle()];
                    if s + 60 >= steps { for i in 0..2 { max_rate = max_rate.max(((now[i] - prev[i]) / dt).abs()); } }
                    prev = now;
                    if s + 60 >= steps {
                        for b in &arm.bodies { max_w = max_w.max(world.bodies[*b].angvel().abs()); }
                        for (_, m) in muscles.iter() { max_t = max_t.max(m.tension()); }
                    }
                }
                let r0 = world.bodies[arm.bodies[0]].rotation().angle();
                let r1 = world.bodies[arm.bodies[1]].rotation().angle();
                println!("{kind:?} iters {iters} {coupling:?}: max|w| {max_w:.3e} pose rate {max_rate:.3e} max T {max_t:.3e} angles {r0:.6} {:.6}", r1 - r0);
            }
        }
    }
}

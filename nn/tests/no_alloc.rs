//! Once a workspace is warm, forward, backward, the Gaussian head, the
//! gradient penalty, clipping and Adam allocate nothing (counted by a
//! global allocator; this file holds one test so nothing else allocates
//! concurrently). With `Threading::Split` the update runs on a rayon worker,
//! as a learner should run it: from outside the pool every parallel call
//! goes through rayon's injector queue, which allocates one block per ~63
//! calls.

mod common;

use common::{random_mat, rng};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use striker_nn::{
    Activation, Adam, AdamConfig, GaussianPolicy, MlpBuilder, MlpWorkspace, PolicyWorkspace,
    Threading, clip_grad_norm,
};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn warm_updates_do_not_allocate() {
    for threading in [Threading::Seq, Threading::Split(2)] {
        let mut r = rng(61);
        let build = |name: &str, out: usize, r: &mut _| {
            MlpBuilder::new(48)
                .name(name)
                .hidden(&[256, 128])
                .activation(Activation::Elu)
                .output(out)
                .threading(threading)
                .build(r)
        };
        let mut policy = GaussianPolicy::new(build("actor", 6, &mut r), 1.0);
        let mut disc = build("disc", 1, &mut r);
        let mut opt = Adam::new(AdamConfig::adam(), policy.params());
        let obs = random_mat(&mut r, 512, 48, 1.0);
        let actions = random_mat(&mut r, 512, 6, 1.0);
        let d_logp = vec![0.01f32; 512];
        let mut logp = vec![0.0f32; 512];
        let (mut pws, mut dws) = (PolicyWorkspace::new(), MlpWorkspace::new());
        let mut update = || {
            let mean = policy.forward(&mut pws, obs.as_ref());
            policy.log_prob(mean, actions.as_ref(), &mut logp);
            policy.params_mut().zero_grad();
            policy.backward(&mut pws, actions.as_ref(), &d_logp, -0.01);
            disc.forward(&mut dws, obs.as_ref());
            disc.params_mut().zero_grad();
            disc.input_grad_penalty_backward(&mut dws, 0.1);
            clip_grad_norm(
                &mut [
                    policy.params_mut().grads_mut(),
                    disc.params_mut().grads_mut(),
                ],
                1.0,
            );
            opt.step(policy.params_mut());
        };
        // Run on a rayon worker: calls from outside the pool go through
        // rayon's global injector queue, which allocates a block per ~63 jobs.
        let allocs = rayon::scope(|_| {
            update();
            update();
            let before = ALLOCS.load(Ordering::Relaxed);
            for _ in 0..5 {
                update();
            }
            ALLOCS.load(Ordering::Relaxed) - before
        });
        assert_eq!(
            allocs, 0,
            "{threading:?}: {allocs} allocations in 5 warm updates"
        );
    }
}

//! The multi-seat contract: the two-seat [`Duel`] with its known rewards,
//! seats bound to controllers ([`Controlled`]), lanes of a [`VecEnv`] over
//! two-seat envs, and the task registry's specs and hashes.

use striker_sim::arena::EngineKind;
use striker_tasks::rollout::{VecEnv, VecStep};
use striker_tasks::{
    ActionSpace, CATCH_DISTANCE, ConstantAction, Controlled, DUEL_STEPS, Duel, Env, Step, Task,
    TaskError, TaskRegistry, TaskSpec,
};

#[test]
fn duel_has_two_seats_with_their_own_spaces_and_known_zero_sum_rewards() {
    let mut env = Duel::new(3);
    let seats = env.seats().to_vec();
    assert_eq!(seats.len(), 2);
    assert_eq!((seats[0].obs_dim, seats[1].obs_dim), (3, 4));
    assert_eq!(seats[0].action_space, ActionSpace::Discrete(3));
    assert_eq!(seats[1].action_space.dim(), 1);
    assert_eq!((env.obs_dim(), env.action_dim()), (7, 2));
    let mut obs = [0.0; 7];
    env.reset(&mut obs);
    let (red, blue) = env.positions();
    assert!(red == 0.0 && (1.0..2.0).contains(&blue));
    assert_eq!(&obs[..3], &[0.0, red, blue]);
    assert_eq!(&obs[3..], &[0.0, blue, red, blue - red]);
    // Red stands, blue flees at full speed: the gap grows 0.1 per step.
    let mut steps = [Step::default(); 2];
    let mut total = [0.0f64; 2];
    for t in 1..=DUEL_STEPS {
        env.step(&[1.0, 1.0], &mut obs, &mut steps);
        let gap = blue + 0.1 * t as f32;
        assert!((steps[0].reward + gap).abs() < 1e-5, "step {t}: {steps:?}");
        assert_eq!(steps[0].reward, -steps[1].reward, "zero-sum");
        total[0] += steps[0].reward as f64;
        total[1] += steps[1].reward as f64;
        let last = t == DUEL_STEPS;
        for s in steps {
            assert_eq!((s.terminated, s.truncated), (false, last), "step {t}");
        }
    }
    assert!((total[0] + total[1]).abs() < 1e-6);
    // A catch: red runs at blue until the gap is below the catch distance.
    env.reset(&mut obs);
    let mut caught = false;
    for _ in 0..DUEL_STEPS {
        env.step(&[2.0, -1.0], &mut obs, &mut steps);
        if steps[0].terminated {
            let gap = -(steps[0].reward - 1.0);
            assert!(gap < CATCH_DISTANCE, "gap {gap}");
            assert_eq!(steps[1].reward, -steps[0].reward);
            assert!(steps[1].terminated, "the episode ends for both seats");
            caught = true;
            break;
        }
    }
    assert!(
        caught,
        "a pursuer closing 0.35 per step catches within 8 steps"
    );
}

#[test]
fn a_bound_seat_is_driven_by_its_controller_and_hidden_from_the_learner() {
    let blue_flees = || Box::new(ConstantAction(vec![1.0])) as _;
    let mut env = Controlled::new(Box::new(Duel::new(5)), vec![None, Some(blue_flees())]);
    assert_eq!(env.seats().len(), 1);
    assert_eq!(env.seats()[0].name, "red");
    assert_eq!(env.obs_dim(), 3);
    let mut reference = Duel::new(5);
    let (mut obs, mut full) = ([0.0; 3], [0.0; 7]);
    env.reset(&mut obs);
    reference.reset(&mut full);
    assert_eq!(&obs[..], &full[..3]);
    let mut both = [Step::default(); 2];
    for _ in 0..DUEL_STEPS {
        let s = env.step_one(&[0.0], &mut obs);
        reference.step(&[0.0, 1.0], &mut full, &mut both);
        assert_eq!(s, both[0], "the free seat sees the inner env's step");
        assert_eq!(env.bound_steps(), &both, "the bound seat's reward is kept");
        assert_eq!(&obs[..], &full[..3]);
    }
}

#[test]
fn vec_env_makes_one_lane_per_seat_and_resets_whole_envs() {
    // Both seats of a two-seat env with equal spaces: two Controlled duels
    // would differ, so use two copies of a symmetric one-seat view each.
    let make = |seed| {
        Box::new(Controlled::new(
            Box::new(Duel::new(seed)),
            vec![None, Some(Box::new(ConstantAction(vec![0.0])) as _)],
        )) as Box<dyn Env>
    };
    let mut v = VecEnv::new(vec![make(1), make(2)], 2);
    assert_eq!((v.num_lanes(), v.seats(), v.obs_dim()), (2, 1, 3));
    let mut obs = vec![0.0; 6];
    v.reset(&mut obs);
    let mut out = VecStep::default();
    let mut episodes = 0;
    for _ in 0..DUEL_STEPS {
        v.step(&[1.0, 1.0], &mut obs, &mut out);
        episodes += out.episodes.len();
    }
    assert_eq!(
        episodes, 2,
        "each standing pursuer's episode ends at the limit"
    );
    assert!(out.truncated.iter().all(|&t| t));
}

#[test]
#[should_panic(expected = "some of its seats only")]
fn an_env_that_ends_the_episode_for_one_seat_only_is_a_bug() {
    struct Split(Duel);
    impl Env for Split {
        fn seats(&self) -> &[striker_tasks::Seat] {
            &self.0.seats()[..1]
        }
        fn reset(&mut self, obs: &mut [f32]) {
            obs.fill(0.0);
        }
        fn step(&mut self, _: &[f32], _: &mut [f32], steps: &mut [Step]) {
            steps[0].terminated = true;
        }
    }
    struct Two(Split, [striker_tasks::Seat; 2]);
    impl Env for Two {
        fn seats(&self) -> &[striker_tasks::Seat] {
            &self.1
        }
        fn reset(&mut self, obs: &mut [f32]) {
            obs.fill(0.0);
        }
        fn step(&mut self, a: &[f32], o: &mut [f32], steps: &mut [Step]) {
            self.0.step(a, o, &mut steps[..1]);
            steps[1] = Step::default();
        }
    }
    let seat = striker_tasks::Seat::new("x", 1, ActionSpace::Discrete(2));
    let two = Two(Split(Duel::new(0)), [seat.clone(), seat]);
    let mut v = VecEnv::new(vec![Box::new(two)], 1);
    let mut obs = vec![0.0; 2];
    v.reset(&mut obs);
    v.step(&[0.0, 0.0], &mut obs, &mut VecStep::default());
}

#[test]
fn specs_are_complete_hashed_and_checked() {
    let r = TaskRegistry::builtin();
    assert_eq!(
        r.names(),
        [
            "boxing", "cartpole", "circle", "distill", "duel", "pendulum", "tracker"
        ]
    );
    let none = toml::Table::new();
    let cp = r.spec("cartpole", &none, EngineKind::Rapier).unwrap();
    let back = TaskSpec::from_toml(&cp.to_toml()).unwrap();
    assert_eq!((back.hash(), &back), (cp.hash(), &cp));
    assert_ne!(
        cp.hash(),
        r.spec("pendulum", &none, EngineKind::Rapier)
            .unwrap()
            .hash()
    );
    // Unknown names and settings a task does not have are refused by name.
    let e = r
        .spec("chess", &none, EngineKind::Rapier)
        .unwrap_err()
        .to_string();
    assert!(e.contains("chess") && e.contains("cartpole"), "{e}");
    let mut extra = toml::Table::new();
    extra.insert("gravity".into(), 3.0.into());
    let e = r
        .spec("cartpole", &extra, EngineKind::Rapier)
        .unwrap_err()
        .to_string();
    assert!(e.contains("gravity"), "{e}");
    // A version the build does not have.
    let old = TaskSpec {
        version: 0,
        ..cp.clone()
    };
    assert!(matches!(
        r.build(&old),
        Err(TaskError::Version { found: 0, .. })
    ));
    // The tracker: defaults filled in, the engine and settings in the hash.
    let t = r.spec("tracker", &none, EngineKind::Rapier).unwrap();
    assert_eq!(t.engine, "rapier");
    assert!(t.config.contains_key("motions_digest") && t.config.contains_key("tracker"));
    let tm = r.spec("tracker", &none, EngineKind::Mujoco).unwrap();
    assert_ne!(t.hash(), tm.hash(), "the engine is part of the spec");
    let mut partial = toml::Table::new();
    partial.insert(
        "tracker".into(),
        toml::from_str::<toml::Table>("action_scale = 0.5")
            .unwrap()
            .into(),
    );
    let ts = r.spec("tracker", &partial, EngineKind::Rapier).unwrap();
    assert_ne!(t.hash(), ts.hash(), "a setting is part of the spec");
    assert_eq!(
        r.spec("tracker", &t.config, EngineKind::Rapier).unwrap(),
        t,
        "a spec is canonical"
    );
    // Clips that differ from the digest are refused.
    let mut forged = t.clone();
    forged
        .config
        .insert("motions_digest".into(), "0000000000000000".into());
    let e = r.build(&forged).err().unwrap().to_string();
    assert!(e.contains("motions_digest"), "{e}");
    let env = r.build(&t).unwrap().env(0, 0);
    assert_eq!(env.seats().len(), 1);
}

#[test]
fn a_new_task_is_added_by_implementing_the_trait_and_registering_it() {
    struct Duels;
    impl Task for Duels {
        fn name(&self) -> &'static str {
            "red_vs_standing"
        }
        fn version(&self) -> u32 {
            3
        }
        fn spec(&self, _: &toml::Table, _: EngineKind) -> Result<TaskSpec, TaskError> {
            Ok(TaskSpec {
                name: self.name().into(),
                version: 3,
                engine: "none".into(),
                config: toml::Table::new(),
            })
        }
        fn build(&self, _: &TaskSpec) -> Result<Box<dyn striker_tasks::EnvMaker>, TaskError> {
            struct Maker;
            impl striker_tasks::EnvMaker for Maker {
                fn env(&self, seed: u64, _: usize) -> Box<dyn Env> {
                    Box::new(Controlled::new(
                        Box::new(Duel::new(seed)),
                        vec![None, Some(Box::new(ConstantAction(vec![0.0])))],
                    ))
                }
            }
            Ok(Box::new(Maker))
        }
    }
    let mut r = TaskRegistry::builtin();
    r.register(Box::new(Duels)).unwrap();
    assert!(matches!(
        r.register(Box::new(Duels)),
        Err(TaskError::Duplicate(_))
    ));
    let spec = r
        .spec("red_vs_standing", &toml::Table::new(), EngineKind::Rapier)
        .unwrap();
    let mut env = r.build(&spec).unwrap().env(1, 0);
    let mut obs = [0.0; 3];
    env.reset(&mut obs);
    assert!(env.step_one(&[1.0], &mut obs).reward < 0.0);
}

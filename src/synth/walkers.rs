//! Walker motion: people enter through the edges of the ground area, walk with smoothly
//! wandering headings (an Ornstein-Uhlenbeck turn rate), step around each other, and leave.
use super::appearance::Appearance;
use super::person::Person;
use crate::dataset::Area;
use crate::geometry::Cylinder;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, StandardNormal};
use std::f64::consts::{FRAC_PI_3, TAU};

/// Integration step, seconds; small enough that avoidance never jumps through a person.
const SUBSTEP: f64 = 0.1;
/// People appear and vanish this far outside the area, so nobody pops up on the ground
/// that is annotated.
pub const ENTRY_MARGIN: f64 = 1.0;
const HEIGHT_RANGE: (f64, f64) = (1.55, 1.95);
const RADIUS_RANGE: (f64, f64) = (0.2, 0.35);
const SPEED_MEAN: f64 = 1.3;
const SPEED_STD: f64 = 0.2;
const SPEED_RANGE: (f64, f64) = (0.8, 1.9);
/// The turn rate relaxes to zero over this many seconds …
const TURN_RELAXATION: f64 = 2.0;
/// … and is driven by noise of this strength (rad/s per √s); its stationary spread is
/// TURN_NOISE·√(TURN_RELAXATION/2) ≈ 0.35 rad/s.
const TURN_NOISE: f64 = 0.35;
/// A missing walker is replaced after about this many seconds.
const SPAWN_DELAY: f64 = 1.0;
/// Free space kept between two people when placing one, metres.
const SPAWN_CLEARANCE: f64 = 0.3;
const SPAWN_ATTEMPTS: usize = 20;
/// Social-force avoidance: a push of this speed at contact, decaying over this distance.
const PUSH_SPEED: f64 = 1.0;
const PUSH_RANGE: f64 = 0.3;
/// Beyond this gap people ignore each other.
const PUSH_CUTOFF: f64 = 1.5;

/// A person and how it is moving.
#[derive(Debug, Clone, PartialEq)]
struct Walker {
    pub person: Person,
    heading: f64,
    turn_rate: f64,
    speed: f64,
}

/// A crowd in one area, reproducible from its seed.
pub struct Crowd {
    area: Area,
    target: usize,
    walkers: Vec<Walker>,
    next_id: i64,
    rng: ChaCha8Rng,
}

impl Crowd {
    /// Starts with `target` people scattered over the area.
    pub fn new(area: Area, target: usize, seed: u64) -> Self {
        let mut crowd = Self {
            area,
            target,
            walkers: Vec::with_capacity(target),
            next_id: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
        };
        for _ in 0..target {
            let x = crowd.rng.random_range(area.xmin..area.xmax);
            let y = crowd.rng.random_range(area.ymin..area.ymax);
            let heading = crowd.rng.random_range(0.0..TAU);
            crowd.try_spawn(x, y, heading);
        }
        crowd
    }

    /// Everyone walking now, in order of appearance.
    pub fn people(&self) -> Vec<Person> {
        self.walkers.iter().map(|w| w.person).collect()
    }

    /// Walks everyone forward by `seconds`, removing who left and admitting newcomers.
    pub fn advance(&mut self, seconds: f64) {
        let steps = (seconds / SUBSTEP).round().max(1.0) as usize;
        let dt = seconds / steps as f64;
        for _ in 0..steps {
            self.step(dt);
        }
    }

    fn step(&mut self, dt: f64) {
        let pushes: Vec<(f64, f64)> = (0..self.walkers.len()).map(|i| self.push(i)).collect();
        for (walker, (push_x, push_y)) in self.walkers.iter_mut().zip(pushes) {
            let noise: f64 = StandardNormal.sample(&mut self.rng);
            walker.turn_rate +=
                -walker.turn_rate / TURN_RELAXATION * dt + TURN_NOISE * dt.sqrt() * noise;
            walker.heading += walker.turn_rate * dt;
            walker.person.cylinder.x += (walker.speed * walker.heading.cos() + push_x) * dt;
            walker.person.cylinder.y += (walker.speed * walker.heading.sin() + push_y) * dt;
        }
        let bounds = expanded(&self.area, ENTRY_MARGIN);
        self.walkers
            .retain(|w| bounds.contains(w.person.cylinder.x, w.person.cylinder.y));
        let missing = self.target.saturating_sub(self.walkers.len());
        if missing > 0 && self.rng.random::<f64>() < missing as f64 * dt / SPAWN_DELAY {
            self.spawn_at_edge();
        }
    }

    /// The avoidance velocity of walker `i`: a push away from everyone close to it.
    fn push(&self, i: usize) -> (f64, f64) {
        let me = &self.walkers[i].person.cylinder;
        let mut push = (0.0, 0.0);
        for (j, other) in self.walkers.iter().enumerate() {
            let other = &other.person.cylinder;
            let (dx, dy) = (me.x - other.x, me.y - other.y);
            let distance = dx.hypot(dy);
            let gap = distance - me.radius - other.radius;
            if j == i || gap > PUSH_CUTOFF || distance < 1e-9 {
                continue;
            }
            let strength = PUSH_SPEED * (-gap.max(0.0) / PUSH_RANGE).exp();
            push.0 += strength * dx / distance;
            push.1 += strength * dy / distance;
        }
        push
    }

    /// A newcomer on the outer edge, heading inwards within ±60°.
    fn spawn_at_edge(&mut self) {
        let bounds = expanded(&self.area, ENTRY_MARGIN);
        let (w, d) = (bounds.width(), bounds.depth());
        for _ in 0..SPAWN_ATTEMPTS {
            // A uniform point on the perimeter, and the inward normal of its edge.
            let s = self.rng.random_range(0.0..2.0 * (w + d));
            let (x, y, inward) = if s < w {
                (bounds.xmin + s, bounds.ymin, TAU / 4.0)
            } else if s < w + d {
                (bounds.xmax, bounds.ymin + s - w, TAU / 2.0)
            } else if s < 2.0 * w + d {
                (bounds.xmax - (s - w - d), bounds.ymax, -TAU / 4.0)
            } else {
                (bounds.xmin, bounds.ymax - (s - 2.0 * w - d), 0.0)
            };
            let heading = inward + self.rng.random_range(-FRAC_PI_3..FRAC_PI_3);
            if self.try_spawn(x, y, heading) {
                return;
            }
        }
    }

    /// Adds a person at (x, y) unless it would stand inside someone; says whether it did.
    fn try_spawn(&mut self, x: f64, y: f64, heading: f64) -> bool {
        let cylinder = Cylinder {
            x,
            y,
            height: self.rng.random_range(HEIGHT_RANGE.0..HEIGHT_RANGE.1),
            radius: self.rng.random_range(RADIUS_RANGE.0..RADIUS_RANGE.1),
        };
        let speed = Normal::new(SPEED_MEAN, SPEED_STD)
            .expect("constant, valid normal")
            .sample(&mut self.rng)
            .clamp(SPEED_RANGE.0, SPEED_RANGE.1);
        let appearance = Appearance::sample(&mut self.rng);
        let crowded = self.walkers.iter().any(|w| {
            let distance = (w.person.cylinder.x - x).hypot(w.person.cylinder.y - y);
            distance < w.person.cylinder.radius + cylinder.radius + SPAWN_CLEARANCE
        });
        if crowded {
            return false;
        }
        self.walkers.push(Walker {
            person: Person {
                id: self.next_id,
                cylinder,
                appearance,
            },
            heading,
            turn_rate: 0.0,
            speed,
        });
        self.next_id += 1;
        true
    }
}

fn expanded(area: &Area, margin: f64) -> Area {
    Area {
        xmin: area.xmin - margin,
        xmax: area.xmax + margin,
        ymin: area.ymin - margin,
        ymax: area.ymax + margin,
    }
}

//! Keep the person being trained from frame to frame. In a room with a
//! passer-by the pose model returns several people, in no stable order; the
//! trainee is the one who was the trainee a moment ago.

use super::{BBox, Person};

pub struct Tracker {
    last: Option<BBox>,
    missed: usize,
    /// Frames without the trainee before the tracker picks someone afresh.
    pub patience: usize,
    /// People whose mean keypoint score is below this are ignored.
    pub min_score: f64,
}

impl Default for Tracker {
    fn default() -> Self {
        Tracker {
            last: None,
            missed: 0,
            patience: 15,
            min_score: 0.2,
        }
    }
}

impl Tracker {
    /// The trainee among `people`, if present. Picks the largest person to
    /// start with (the one standing in front of the robot), then follows
    /// them by box overlap, or by nearness when they move fast.
    pub fn pick<'a>(&mut self, people: &'a [Person]) -> Option<&'a Person> {
        let candidates: Vec<&Person> = people
            .iter()
            .filter(|p| p.score >= self.min_score)
            .collect();
        let chosen = match self.last {
            Some(prev) => {
                let by_overlap = candidates
                    .iter()
                    .map(|p| (*p, p.bbox.iou(&prev)))
                    .filter(|(_, iou)| *iou >= 0.3)
                    .max_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(p, _)| p);
                by_overlap.or_else(|| {
                    let (cx, cy) = prev.centre();
                    let reach =
                        ((prev.x1 - prev.x0).powi(2) + (prev.y1 - prev.y0).powi(2)).sqrt() * 0.5;
                    candidates
                        .iter()
                        .map(|p| {
                            let (x, y) = p.bbox.centre();
                            (*p, ((x - cx).powi(2) + (y - cy).powi(2)).sqrt())
                        })
                        .filter(|(_, d)| *d <= reach)
                        .min_by(|a, b| a.1.total_cmp(&b.1))
                        .map(|(p, _)| p)
                })
            }
            None => None,
        };
        let chosen = chosen.or_else(|| {
            if self.last.is_some() && self.missed < self.patience {
                None
            } else {
                candidates
                    .iter()
                    .max_by(|a, b| (a.bbox.area() * a.score).total_cmp(&(b.bbox.area() * b.score)))
                    .copied()
            }
        });
        match chosen {
            Some(p) => {
                self.last = Some(p.bbox);
                self.missed = 0;
            }
            None => self.missed += 1,
        }
        chosen
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trainer::Keypoint;

    fn person(x: f64, w: f64) -> Person {
        Person {
            keypoints: [Keypoint {
                x,
                y: 0.0,
                score: 0.9,
            }; 17],
            score: 0.9,
            bbox: BBox {
                x0: x,
                y0: 0.0,
                x1: x + w,
                y1: 2.0 * w,
            },
        }
    }

    #[test]
    fn follows_the_trainee_not_the_bigger_passer_by() {
        let mut t = Tracker::default();
        let first = [person(100.0, 100.0), person(400.0, 50.0)];
        assert_eq!(t.pick(&first).unwrap().bbox.x0, 100.0);
        // A larger passer-by walks in front; the trainee moved a little.
        let next = [person(300.0, 150.0), person(110.0, 100.0)];
        assert_eq!(t.pick(&next).unwrap().bbox.x0, 110.0);
        // The trainee leaves the frame: nobody is chosen for a while...
        let gone = [person(600.0, 150.0)];
        assert!(t.pick(&gone).is_none());
        // ...then the tracker starts again on whoever is there.
        for _ in 0..20 {
            t.pick(&gone);
        }
        assert_eq!(t.pick(&gone).unwrap().bbox.x0, 600.0);
    }
}

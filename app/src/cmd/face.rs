//! `tutor face enroll|identify|list|forget`: the face database by hand.

use crate::wiring::home::Home;
use crate::wiring::senses::{face_db, face_model, SenseArgs};
use anyhow::{anyhow, Result};
use clap::Subcommand;
use serde_json::json;
use std::path::PathBuf;
use tutor_engine::perception::faces::{Identity, QualityGate};
use tutor_engine::perception::FaceEncoder;
use tutor_models::vision::image_ops::load;

#[derive(Subcommand)]
pub enum FaceCommand {
    /// Remember NAME's face from one or more photos (the good ones are kept)
    Enroll {
        name: String,
        #[arg(required = true)]
        images: Vec<PathBuf>,
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        senses: SenseArgs,
    },
    /// Who is in this photo: a known name with its distance, or unknown
    Identify {
        image: PathBuf,
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        senses: SenseArgs,
    },
    /// The people whose faces are known
    List {
        #[command(flatten)]
        senses: SenseArgs,
    },
}

pub fn run(home: &Home, cmd: FaceCommand) -> Result<()> {
    match cmd {
        FaceCommand::Enroll {
            name,
            images,
            json,
            senses,
        } => {
            let mut enc = face_model(home, &senses)?;
            let mut db = face_db(home, &senses)?;
            let mut candidates = vec![];
            for p in &images {
                let img = load(p).map_err(|e| anyhow!("{e}"))?;
                match enc
                    .observe(&img)
                    .map_err(|e| anyhow!("{e}"))?
                    .into_iter()
                    .next()
                {
                    Some(o) => {
                        if let Some(why) = QualityGate::default().reject(&o.quality) {
                            eprintln!("{}: skipped: {why}", p.display());
                        }
                        candidates.push(o);
                    }
                    None => eprintln!("{}: no face found", p.display()),
                }
            }
            let kept = db
                .enroll(&name, &candidates, &QualityGate::default())
                .map_err(|e| anyhow!("{e}"))?;
            if json {
                println!(
                    "{}",
                    json!({"name": name, "embeddings": kept, "images": images.len()})
                );
            } else {
                println!("enrolled {name}: {kept} embedding(s) kept");
            }
        }
        FaceCommand::Identify {
            image,
            json,
            senses,
        } => {
            let mut enc = face_model(home, &senses)?;
            let db = face_db(home, &senses)?;
            let img = load(&image).map_err(|e| anyhow!("{e}"))?;
            let found = enc.observe(&img).map_err(|e| anyhow!("{e}"))?;
            let Some(o) = found.first() else {
                if json {
                    println!("{}", json!({"found": false}));
                } else {
                    println!("no face found in {}", image.display());
                }
                return Ok(());
            };
            let id = db.identify(&o.embedding);
            if json {
                let (name, distance, nearest) = match &id {
                    Identity::Known(m) => (Some(m.name.clone()), Some(m.distance), None),
                    Identity::Unknown { nearest } => (None, None, nearest.clone()),
                };
                println!(
                    "{}",
                    json!({"found": true, "faces": found.len(), "name": name, "distance": distance, "nearest": nearest,
                        "threshold": db.threshold, "bbox": o.bbox, "quality": o.quality})
                );
            } else {
                match id {
                    Identity::Known(m) => println!(
                        "{} (distance {:.3}, threshold {:.2})",
                        m.name, m.distance, db.threshold
                    ),
                    Identity::Unknown { nearest: Some(m) } => {
                        println!(
                            "unknown (nearest {} at {:.3}, threshold {:.2})",
                            m.name, m.distance, db.threshold
                        )
                    }
                    Identity::Unknown { nearest: None } => println!("unknown (no faces enrolled)"),
                }
            }
        }
        FaceCommand::List { senses } => {
            for n in face_db(home, &senses)?.names() {
                println!("{n}");
            }
        }
    }
    Ok(())
}

//! Seeing on local ONNX models through ONNX Runtime (loaded once by
//! [`crate::onnx`], which the Piper voice shares): MoveNet MultiPose for keypoints,
//! BlazeFace for faces, the dlib ResNet for face embeddings; and the frame
//! sources (image files, directories, videos and cameras through ffmpeg).

pub mod blazeface;
pub mod descriptor;
pub mod frames;
pub mod image_ops;
pub mod movenet;

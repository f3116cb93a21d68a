//! The f64 interpreter of the IR: runs a surface on given uniform values and per-pixel
//! inputs. It is the oracle every backend is checked against.

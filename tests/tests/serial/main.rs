//! The bit-serial primitives of the microcode backend (`back::pxpl::serial`, the one set
//! the lowering composes) run on the simulator against exact integer arithmetic:
//! exhaustive for operands up to 8 bits, random (proptest) up to 32 bits, signed and
//! unsigned, with enable masks on and off; plus exact clock counts.

mod cordic;
mod costs;
mod exhaustive;
mod harness;
mod random;

//! The readable text form of the IR (`ppsl build X --emit ir`, the IR snapshots).

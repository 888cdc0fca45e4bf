//! The reference renderer: the textbook scan-line form in f64.

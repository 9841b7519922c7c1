//! Stage sweep (filled below).

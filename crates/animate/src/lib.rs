//! Animation (paper §II, §V–VII): face models driven by MPEG-4 FAPs, rendered and exported.

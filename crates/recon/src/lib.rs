//! 3-D recovery with a known camera (paper §III-E) and extraction of MPEG-4 FAPs from 3-D feature points.

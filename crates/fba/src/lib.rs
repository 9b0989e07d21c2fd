//! MPEG-4 Face and Body Animation (ISO/IEC 14496-2, FBA): the vocabulary of the whole project.

# Filled by the synthesizer component (Eigen only).

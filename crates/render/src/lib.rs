//! Vision-simulated rendering: depth layers, their blur by depth PSFs, compositing.

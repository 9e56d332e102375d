"""The drivers behind core.interfaces: sim (pybullet), irb120 (EGM + RWS), netft (RDT), realsense;
the cell file (cell.py, cells/), the servo law both arms share (servo_law.py), recording windows
over a streaming sensor (ft_gate.py). Each driver stands alone. docs/real-cell.md, docs/sim-cell.md."""

"""The planner: where to press, how hard and which way to pull so that the object tips first
(press_planner, belief, retry), the Mode 1 push (push_plan), the press-and-pull arcs (arc), a far edge
tipped by a push (push_over), joint moves clear of the object (clearance). docs/planner.md."""

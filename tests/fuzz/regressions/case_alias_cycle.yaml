# An alias inside the node it names, in a section of case keys.
gearbox: &g
  backlash: *g

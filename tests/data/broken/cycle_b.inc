# part of include_cycle.rules
include "include_cycle.rules"

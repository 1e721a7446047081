#pragma once
// The BVH tests' two-joint file head (a 6-channel root and a 3-channel
// spine with an end site), up to and including "MOTION". Its line numbers
// are in the comments: the tests' expected error lines count from them.
#include <string>

namespace mp_test {

inline const std::string kTwoJointHierarchy =
    "HIERARCHY\n"                                                               // 1
    "ROOT Hips\n"                                                               // 2
    "{\n"                                                                       // 3
    "\tOFFSET 0 0 0\n"                                                          // 4
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"  // 5
    "\tJOINT Spine\n"                                                           // 6
    "\t{\n"                                                                     // 7
    "\t\tOFFSET 0 10 0\n"                                                       // 8
    "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"                            // 9
    "\t\tEnd Site\n"                                                            // 10
    "\t\t{\n"                                                                   // 11
    "\t\t\tOFFSET 0 5 0\n"                                                      // 12
    "\t\t}\n"                                                                   // 13
    "\t}\n"                                                                     // 14
    "}\n"                                                                       // 15
    "MOTION\n";                                                                 // 16

}  // namespace mp_test

<?xml version="1.0"?>
<package format="2">
  <name>redundant_arm</name>
  <version>0.1.0</version>
  <description>SDFormat model of the NASA 7-DOF redundant arm's positioning arm.</description>
  <maintainer email="maintainers@example.invalid">redundant-arm maintainers</maintainer>
  <license>BSD-3-Clause</license>
</package>

<?xml version="1.0"?>
<!-- Makes the models resolvable as package://drake_ivc/<file> by Drake's
     parser, from a checkout and from an installed package alike. -->
<package format="2">
  <name>drake_ivc</name>
  <version>0.1.0</version>
  <description>Robot models of drake-ivc (invariance-controlled balance).</description>
  <maintainer email="drake-ivc@example.org">drake-ivc developers</maintainer>
  <license>BSD-3-Clause</license>
</package>

<?xml version="1.0"?>
<package format="2">
  <name>drake_singular</name>
  <version>0.1.0</version>
  <description>Robot models of drake-singular: the PUMA 560 and a 3R planar arm.</description>
  <maintainer email="drake-singular@example.invalid">drake-singular developers</maintainer>
  <license>BSD-3-Clause</license>
</package>

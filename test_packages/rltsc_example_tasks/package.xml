<?xml version="1.0"?>
<package format="2">
  <name>rltsc_example_tasks</name>
  <version>0.1.0</version>
  <description>
    A user's own task class as a plugin, built in a package of its own
    against rltsc_sim and loaded by a task file (plugin: LIBRARY:CLASS):
    the example docs/tasks.md describes and the test that proves the route.
  </description>
  <maintainer email="rltsc@example.org">RLTSC developers</maintainer>
  <license>MIT</license>
  <buildtool_depend>catkin</buildtool_depend>
  <depend>rltsc_sim</depend>
  <test_depend>rosunit</test_depend>
</package>

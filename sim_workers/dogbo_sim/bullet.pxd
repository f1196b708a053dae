# The physics world, driven through Bullet's C client API (bullet.pyx); simulation.py cimports it.

ctypedef void* Handle

cdef struct JointSensorState:
    double position
    double velocity
    double force_torque[6]
    double motor_torque

cdef struct ContactPointData:
    int flags
    int body_a
    int body_b
    int link_a
    int link_b
    double position_on_a[3]
    double position_on_b[3]
    double normal_on_b[3]
    double distance
    double normal_force
    double friction1
    double friction2
    double friction_dir1[3]
    double friction_dir2[3]

cdef struct ContactInformation:
    int count
    ContactPointData* points


cdef class World:
    cdef Handle client
    cdef int q_index[16]  # per joint of the last loaded body: its position and velocity slots
    cdef int u_index[16]
    cdef int n_joints
    cdef bint clock_steps
    cdef double step_seconds
    cdef long steps_timed

    cdef Handle _live(self) except NULL
    cdef int _check_joint(self, int j) except -1
    cpdef int load_urdf(self, str path, bint fixed_base, int flags) except -1
    cpdef void reset_simulation(self) except *
    cpdef void set_gravity(self, double gx, double gy, double gz) except *
    cpdef void set_engine(self, double time_step, int solver_iterations, int deterministic_pairs) except *
    cpdef int add_plane(self) except -1
    cpdef void change_dynamics(self, int body, int link, double lateral_friction=*, double linear_damping=*,
                               double angular_damping=*, double contact_stiffness=*,
                               double contact_damping=*) except *
    cpdef void reset_joint(self, int body, int joint, double value, double rate) except *
    cpdef void disable_motors(self, int body, list joints) except *
    cpdef int save_state(self) except -1
    cpdef void restore_state(self, int state_id) except *
    cpdef void remove_state(self, int state_id) except *
    cpdef void step(self) except *
    cpdef void close(self)

    cdef int read_joints(self, int body, int n, double* q, double* qd) except -1
    cdef int contacts(self, int body_a, int body_b, ContactInformation* out) except -1
    cdef void torques(self, int body, int j0, int j1, double f0, double f1) except *
    cdef void position_targets(self, int body, int j0, int j1, double p0, double p1, double v0, double v1,
                               double force, double kp, double kd) except *

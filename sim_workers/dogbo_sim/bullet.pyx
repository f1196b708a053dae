# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False
"""The physics world through Bullet's C client API, the one pybullet wraps, without the Python layer.

The simulator's 1 kHz loop asks the world for the joint states and the foot contacts, sets four motors and
steps it. Through pybullet's Python functions those calls cost about 6 us a tick beside a 16 us physics step:
each builds tuples of Python floats (7 joints with 6-element reaction forces, 14-field contacts) and parses its
keyword arguments. Here the same commands go to the same physics server as C calls on C structs.

The functions come from pybullet's own shared library (it exports Bullet's C API), looked up once at import,
so there is one Bullet build and no second copy to keep in step. Every method issues the command sequence
pybullet's function of the same name issues (pybullet 3.2.7, ``examples/pybullet/pybullet.c``), defaults
included, so a world built and run here is bit for bit the world pybullet would build and run
(tests/sim_workers/test_golden_runs.py holds results recorded through pybullet's Python API).
"""

cdef extern from "<dlfcn.h>" nogil:
    void* dlopen(const char* filename, int flags)
    void* dlsym(void* handle, const char* symbol)
    char* dlerror()
    enum:
        RTLD_NOW
        RTLD_LOCAL
        RTLD_NOLOAD

import pybullet

# Status and mode values of pybullet 3.2.7's SharedMemoryPublic.h.
cdef enum:
    CONTROL_MODE_VELOCITY = 0
    CONTROL_MODE_TORQUE = 1
    CONTROL_MODE_POSITION_VELOCITY_PD = 2
    CMD_URDF_LOADING_COMPLETED = 6
    CMD_ACTUAL_STATE_UPDATE_COMPLETED = 21
    CMD_CONTACT_POINT_INFORMATION_COMPLETED = 39
    CMD_SYNC_BODY_INFO_COMPLETED = 66
    CMD_CREATE_COLLISION_SHAPE_COMPLETED = 80
    CMD_CREATE_MULTI_BODY_COMPLETED = 84
    CMD_SAVE_STATE_COMPLETED = 93
    CMD_RESTORE_STATE_COMPLETED = 95
    MAX_JOINTS = 16

cdef extern from "<time.h>" nogil:
    ctypedef long time_t
    cdef struct timespec:
        time_t tv_sec
        long tv_nsec
    int clock_gettime(int clock_id, timespec* tp)
    enum:
        CLOCK_THREAD_CPUTIME_ID


cdef inline double _thread_cpu_seconds() noexcept nogil:
    cdef timespec ts
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts)
    return ts.tv_sec + 1e-9 * ts.tv_nsec

cdef struct JointInfo:  # b3JointInfo
    char link_name[1024]
    char joint_name[1024]
    int joint_type
    int q_index
    int u_index
    int joint_index
    int flags
    double damping, friction, lower_limit, upper_limit, max_force, max_velocity
    double parent_frame[7]
    double child_frame[7]
    double axis[3]
    int parent_index, q_size, u_size

ctypedef Handle (*f_connect)() noexcept nogil
ctypedef void (*f_client)(Handle) noexcept nogil
ctypedef int (*f_client_int)(Handle) noexcept nogil
ctypedef Handle (*f_init)(Handle) noexcept nogil
ctypedef Handle (*f_init_i)(Handle, int) noexcept nogil
ctypedef Handle (*f_init_ii)(Handle, int, int) noexcept nogil
ctypedef Handle (*f_init_s)(Handle, const char*) noexcept nogil
ctypedef Handle (*f_submit)(Handle, Handle) noexcept nogil
ctypedef int (*f_status)(Handle) noexcept nogil
ctypedef int (*f_cmd_i)(Handle, int) noexcept nogil
ctypedef void (*f_cmd_i_void)(Handle, int) noexcept nogil
ctypedef int (*f_cmd_s)(Handle, const char*) noexcept nogil
ctypedef int (*f_cmd_d)(Handle, double) noexcept nogil
ctypedef int (*f_cmd_ddd)(Handle, double, double, double) noexcept nogil
ctypedef int (*f_cmd_dddd)(Handle, double, double, double, double) noexcept nogil
ctypedef int (*f_cmd_id)(Handle, int, double) noexcept nogil
ctypedef int (*f_cmd_iid)(Handle, int, int, double) noexcept nogil
ctypedef int (*f_cmd_iidd)(Handle, int, int, double, double) noexcept nogil
ctypedef int (*f_cmd_plane)(Handle, const double*, double) noexcept nogil
ctypedef int (*f_cmd_base)(Handle, double, int, int, const double*, const double*, const double*,
                           const double*) noexcept nogil
ctypedef int (*f_num_joints)(Handle, int) noexcept nogil
ctypedef int (*f_joint_info)(Handle, int, int, JointInfo*) noexcept nogil
ctypedef int (*f_joint_state)(Handle, Handle, int, JointSensorState*) noexcept nogil
ctypedef void (*f_contact_info)(Handle, ContactInformation*) noexcept nogil
ctypedef int (*f_pose_joint)(Handle, Handle, int, double) noexcept nogil


cdef struct Api:
    f_connect connect_direct
    f_client disconnect
    f_client_int can_submit
    f_submit submit
    f_status status_type
    f_status status_body
    f_status status_shape
    f_status status_state_id
    f_init sync_body_info
    f_init sync_user_data
    f_init reset_simulation
    f_cmd_i reset_simulation_flags
    f_init physics_param
    f_cmd_ddd set_gravity
    f_cmd_i set_solver_iterations
    f_cmd_d set_time_step
    f_cmd_i set_deterministic_pairs
    f_init collision_shape
    f_cmd_plane add_plane
    f_init multi_body
    f_cmd_base multi_body_base
    f_init change_dynamics
    f_cmd_iid set_lateral_friction
    f_cmd_id set_linear_damping
    f_cmd_id set_angular_damping
    f_cmd_iidd set_contact_stiffness_damping
    f_init_s load_urdf
    f_cmd_i urdf_flags
    f_cmd_ddd urdf_position
    f_cmd_dddd urdf_orientation
    f_cmd_i urdf_fixed_base
    f_num_joints num_joints
    f_joint_info joint_info
    f_init_ii joint_control
    f_cmd_id set_velocity
    f_cmd_id set_kd
    f_cmd_id set_kp
    f_cmd_id set_max_force
    f_cmd_id set_force_torque
    f_cmd_id set_position
    f_init_i pose
    f_pose_joint pose_position
    f_pose_joint pose_velocity
    f_init_i actual_state
    f_joint_state joint_state
    f_init contact_request
    f_cmd_i_void contact_body_a
    f_cmd_i_void contact_body_b
    f_contact_info contact_info
    f_init step
    f_init save_state
    f_init load_state
    f_cmd_i load_state_id
    f_cmd_s load_state_file
    f_init_i remove_state


cdef Api api
cdef void* _library = dlopen(pybullet.__file__.encode(), RTLD_NOW | RTLD_NOLOAD | RTLD_LOCAL)
if _library == NULL:
    raise ImportError(f"cannot reach pybullet's library: {(<bytes>dlerror()).decode()}")


cdef void* _symbol(const char* name) except NULL:
    cdef void* f = dlsym(_library, name)
    if f == NULL:
        raise ImportError(f"pybullet's library lacks {name.decode()}")
    return f


api.connect_direct = <f_connect>_symbol(b"b3ConnectPhysicsDirect")
api.disconnect = <f_client>_symbol(b"b3DisconnectSharedMemory")
api.can_submit = <f_client_int>_symbol(b"b3CanSubmitCommand")
api.submit = <f_submit>_symbol(b"b3SubmitClientCommandAndWaitStatus")
api.status_type = <f_status>_symbol(b"b3GetStatusType")
api.status_body = <f_status>_symbol(b"b3GetStatusBodyIndex")
api.status_shape = <f_status>_symbol(b"b3GetStatusCollisionShapeUniqueId")
api.status_state_id = <f_status>_symbol(b"b3GetStatusGetStateId")
api.sync_body_info = <f_init>_symbol(b"b3InitSyncBodyInfoCommand")
api.sync_user_data = <f_init>_symbol(b"b3InitSyncUserDataCommand")
api.reset_simulation = <f_init>_symbol(b"b3InitResetSimulationCommand")
api.reset_simulation_flags = <f_cmd_i>_symbol(b"b3InitResetSimulationSetFlags")
api.physics_param = <f_init>_symbol(b"b3InitPhysicsParamCommand")
api.set_gravity = <f_cmd_ddd>_symbol(b"b3PhysicsParamSetGravity")
api.set_solver_iterations = <f_cmd_i>_symbol(b"b3PhysicsParamSetNumSolverIterations")
api.set_time_step = <f_cmd_d>_symbol(b"b3PhysicsParamSetTimeStep")
api.set_deterministic_pairs = <f_cmd_i>_symbol(b"b3PhysicsParameterSetDeterministicOverlappingPairs")
api.collision_shape = <f_init>_symbol(b"b3CreateCollisionShapeCommandInit")
api.add_plane = <f_cmd_plane>_symbol(b"b3CreateCollisionShapeAddPlane")
api.multi_body = <f_init>_symbol(b"b3CreateMultiBodyCommandInit")
api.multi_body_base = <f_cmd_base>_symbol(b"b3CreateMultiBodyBase")
api.change_dynamics = <f_init>_symbol(b"b3InitChangeDynamicsInfo")
api.set_lateral_friction = <f_cmd_iid>_symbol(b"b3ChangeDynamicsInfoSetLateralFriction")
api.set_linear_damping = <f_cmd_id>_symbol(b"b3ChangeDynamicsInfoSetLinearDamping")
api.set_angular_damping = <f_cmd_id>_symbol(b"b3ChangeDynamicsInfoSetAngularDamping")
api.set_contact_stiffness_damping = <f_cmd_iidd>_symbol(b"b3ChangeDynamicsInfoSetContactStiffnessAndDamping")
api.load_urdf = <f_init_s>_symbol(b"b3LoadUrdfCommandInit")
api.urdf_flags = <f_cmd_i>_symbol(b"b3LoadUrdfCommandSetFlags")
api.urdf_position = <f_cmd_ddd>_symbol(b"b3LoadUrdfCommandSetStartPosition")
api.urdf_orientation = <f_cmd_dddd>_symbol(b"b3LoadUrdfCommandSetStartOrientation")
api.urdf_fixed_base = <f_cmd_i>_symbol(b"b3LoadUrdfCommandSetUseFixedBase")
api.num_joints = <f_num_joints>_symbol(b"b3GetNumJoints")
api.joint_info = <f_joint_info>_symbol(b"b3GetJointInfo")
api.joint_control = <f_init_ii>_symbol(b"b3JointControlCommandInit2")
api.set_velocity = <f_cmd_id>_symbol(b"b3JointControlSetDesiredVelocity")
api.set_kd = <f_cmd_id>_symbol(b"b3JointControlSetKd")
api.set_kp = <f_cmd_id>_symbol(b"b3JointControlSetKp")
api.set_max_force = <f_cmd_id>_symbol(b"b3JointControlSetMaximumForce")
api.set_force_torque = <f_cmd_id>_symbol(b"b3JointControlSetDesiredForceTorque")
api.set_position = <f_cmd_id>_symbol(b"b3JointControlSetDesiredPosition")
api.pose = <f_init_i>_symbol(b"b3CreatePoseCommandInit")
api.pose_position = <f_pose_joint>_symbol(b"b3CreatePoseCommandSetJointPosition")
api.pose_velocity = <f_pose_joint>_symbol(b"b3CreatePoseCommandSetJointVelocity")
api.actual_state = <f_init_i>_symbol(b"b3RequestActualStateCommandInit")
api.joint_state = <f_joint_state>_symbol(b"b3GetJointState")
api.contact_request = <f_init>_symbol(b"b3InitRequestContactPointInformation")
api.contact_body_a = <f_cmd_i_void>_symbol(b"b3SetContactFilterBodyA")
api.contact_body_b = <f_cmd_i_void>_symbol(b"b3SetContactFilterBodyB")
api.contact_info = <f_contact_info>_symbol(b"b3GetContactPointInformation")
api.step = <f_init>_symbol(b"b3InitStepSimulationCommand")
api.save_state = <f_init>_symbol(b"b3SaveStateCommandInit")
api.load_state = <f_init>_symbol(b"b3LoadStateCommandInit")
api.load_state_id = <f_cmd_i>_symbol(b"b3LoadStateSetStateId")
api.load_state_file = <f_cmd_s>_symbol(b"b3LoadStateSetFileName")
api.remove_state = <f_init_i>_symbol(b"b3InitRemoveStateCommand")


class PhysicsError(RuntimeError):
    """The physics server refused a command."""


cdef class World:
    """One in-process physics server (pybullet's DIRECT mode) and the commands the simulator gives it."""

    def __cinit__(self):
        self.client = api.connect_direct()
        if self.client == NULL or not api.can_submit(self.client):
            raise PhysicsError("cannot start a physics server")
        # As pybullet's connect does.
        if api.status_type(api.submit(self.client, api.sync_body_info(self.client))) != CMD_SYNC_BODY_INFO_COMPLETED:
            raise PhysicsError("the physics server did not report its bodies")
        api.submit(self.client, api.sync_user_data(self.client))
        self.n_joints = 0

    def __dealloc__(self):
        self.close()

    cdef Handle _live(self) except NULL:
        if self.client == NULL:
            raise PhysicsError("the world is closed")
        return self.client

    cpdef void close(self):
        if self.client != NULL:
            api.disconnect(self.client)
            self.client = NULL

    cpdef void reset_simulation(self) except *:
        cdef Handle c = self._live()
        cdef Handle cmd = api.reset_simulation(c)
        api.reset_simulation_flags(cmd, 0)
        api.submit(c, cmd)
        self.n_joints = 0

    cpdef void set_gravity(self, double gx, double gy, double gz) except *:
        cdef Handle c = self._live()
        cdef Handle cmd = api.physics_param(c)
        api.set_gravity(cmd, gx, gy, gz)
        api.submit(c, cmd)

    cpdef void set_engine(self, double time_step, int solver_iterations, int deterministic_pairs) except *:
        """setPhysicsEngineParameter(fixedTimeStep, numSolverIterations, deterministicOverlappingPairs)."""
        cdef Handle c = self._live()
        cdef Handle cmd = api.physics_param(c)
        api.set_solver_iterations(cmd, solver_iterations)
        api.set_time_step(cmd, time_step)
        api.set_deterministic_pairs(cmd, deterministic_pairs)
        api.submit(c, cmd)

    cpdef int add_plane(self) except -1:
        """A static ground plane through the origin, normal +z: its body id."""
        cdef Handle c = self._live()
        cdef double normal[3]
        cdef double origin[3]
        cdef double identity[4]
        normal[:] = [0.0, 0.0, 1.0]
        origin[:] = [0.0, 0.0, 0.0]
        identity[:] = [0.0, 0.0, 0.0, 1.0]
        cdef Handle cmd = api.collision_shape(c)
        api.add_plane(cmd, normal, 0.0)
        cdef Handle status = api.submit(c, cmd)
        if api.status_type(status) != CMD_CREATE_COLLISION_SHAPE_COMPLETED:
            raise PhysicsError("cannot create the ground's shape")
        cdef int shape = api.status_shape(status)
        cmd = api.multi_body(c)
        api.multi_body_base(cmd, 0.0, shape, -1, origin, identity, origin, identity)
        status = api.submit(c, cmd)
        if api.status_type(status) != CMD_CREATE_MULTI_BODY_COMPLETED:
            raise PhysicsError("cannot create the ground")
        return api.status_body(status)

    cpdef void change_dynamics(self, int body, int link, double lateral_friction=-1, double linear_damping=-1,
                               double angular_damping=-1, double contact_stiffness=-1,
                               double contact_damping=-1) except *:
        """changeDynamics with these keywords; a negative value leaves the property as it is."""
        cdef Handle c = self._live()
        cdef Handle cmd = api.change_dynamics(c)
        if lateral_friction >= 0:
            api.set_lateral_friction(cmd, body, link, lateral_friction)
        if linear_damping >= 0:  # per body, as in pybullet
            api.set_linear_damping(cmd, body, linear_damping)
        if angular_damping >= 0:
            api.set_angular_damping(cmd, body, angular_damping)
        if contact_stiffness >= 0 and contact_damping >= 0:
            api.set_contact_stiffness_damping(cmd, body, link, contact_stiffness, contact_damping)
        api.submit(c, cmd)

    cpdef int load_urdf(self, str path, bint fixed_base, int flags) except -1:
        """The body's id; its joints' state slots are kept for the fast calls."""
        cdef Handle c = self._live()
        cdef bytes raw = path.encode()
        cdef Handle cmd = api.load_urdf(c, raw)
        api.urdf_flags(cmd, flags)
        api.urdf_position(cmd, 0.0, 0.0, 0.0)
        api.urdf_orientation(cmd, 0.0, 0.0, 0.0, 1.0)
        if fixed_base:
            api.urdf_fixed_base(cmd, 1)
        cdef Handle status = api.submit(c, cmd)
        if api.status_type(status) != CMD_URDF_LOADING_COMPLETED:
            raise PhysicsError(f"cannot load {path}")
        cdef int body = api.status_body(status)
        cdef int n = api.num_joints(c, body)
        if n > MAX_JOINTS:
            raise PhysicsError(f"{path} has {n} joints; at most {MAX_JOINTS}")
        cdef JointInfo info
        cdef int j
        for j in range(n):
            api.joint_info(c, body, j, &info)
            self.q_index[j], self.u_index[j] = info.q_index, info.u_index
        self.n_joints = n
        return body

    @property
    def joints(self) -> int:
        """The last loaded body's joint count."""
        return self.n_joints

    cpdef void reset_joint(self, int body, int joint, double value, double rate) except *:
        cdef Handle c = self._live()
        cdef Handle cmd = api.pose(c, body)
        api.pose_position(c, cmd, joint, value)
        api.pose_velocity(c, cmd, joint, rate)
        api.submit(c, cmd)

    cpdef void disable_motors(self, int body, list joints) except *:
        """setJointMotorControlArray(VELOCITY_CONTROL, forces=0): the joints move freely or under torques."""
        cdef Handle c = self._live()
        cdef Handle cmd = api.joint_control(c, body, CONTROL_MODE_VELOCITY)
        cdef int j
        for j in joints:
            self._check_joint(j)
            api.set_velocity(cmd, self.u_index[j], 0.0)
            api.set_kd(cmd, self.u_index[j], 1.0)
            api.set_max_force(cmd, self.u_index[j], 0.0)
        api.submit(c, cmd)

    cdef int _check_joint(self, int j) except -1:
        if j < 0 or j >= self.n_joints:
            raise PhysicsError(f"no joint {j}; the body has {self.n_joints}")
        return 0

    cpdef int save_state(self) except -1:
        cdef Handle c = self._live()
        cdef Handle status = api.submit(c, api.save_state(c))
        if api.status_type(status) != CMD_SAVE_STATE_COMPLETED:
            raise PhysicsError("cannot save the world's state")
        return api.status_state_id(status)

    cpdef void restore_state(self, int state_id) except *:
        cdef Handle c = self._live()
        cdef Handle cmd = api.load_state(c)
        api.load_state_id(cmd, state_id)
        api.load_state_file(cmd, b"")  # pybullet passes its default, an empty name
        if api.status_type(api.submit(c, cmd)) != CMD_RESTORE_STATE_COMPLETED:
            raise PhysicsError(f"cannot restore state {state_id}")

    cpdef void remove_state(self, int state_id) except *:
        cdef Handle c = self._live()
        if state_id >= 0 and api.can_submit(c):
            api.submit(c, api.remove_state(c, state_id))

    cpdef void step(self) except *:
        cdef Handle c = self._live()
        cdef double t0
        if not api.can_submit(c):
            return
        if self.clock_steps:
            t0 = _thread_cpu_seconds()
            api.submit(c, api.step(c))
            self.step_seconds += _thread_cpu_seconds() - t0
            self.steps_timed += 1
        else:
            api.submit(c, api.step(c))

    def time_steps(self, bint on=True) -> None:
        """Count the thread's CPU time inside ``step`` (benchmarks/sim_speed.py: the physics' share of a run)."""
        self.clock_steps = on
        self.step_seconds = 0.0
        self.steps_timed = 0

    @property
    def step_clock(self) -> tuple[float, int]:
        """CPU seconds inside ``step`` and the steps counted since ``time_steps``."""
        return self.step_seconds, self.steps_timed

    @staticmethod
    def clock_overhead(int n=100000) -> float:
        """CPU seconds one pair of the step clock's reads adds to what it measures."""
        cdef double t0, total = 0.0
        cdef int i
        for i in range(n):
            t0 = _thread_cpu_seconds()
            total += _thread_cpu_seconds() - t0
        return total / n

    cdef int read_joints(self, int body, int n, double* q, double* qd) except -1:
        """getJointStates of joints 0..n-1: positions into q, rates into qd."""
        cdef Handle c = self._live()
        cdef Handle status = api.submit(c, api.actual_state(c, body))
        if api.status_type(status) != CMD_ACTUAL_STATE_UPDATE_COMPLETED:
            raise PhysicsError("cannot read the joint states")
        cdef JointSensorState s
        cdef int j
        for j in range(n):
            if not api.joint_state(c, status, j, &s):
                raise PhysicsError(f"cannot read joint {j}")
            q[j], qd[j] = s.position, s.velocity
        return 0

    cdef int contacts(self, int body_a, int body_b, ContactInformation* out) except -1:
        """getContactPoints(body_a, body_b): the points stay valid until the next command."""
        cdef Handle c = self._live()
        cdef Handle cmd = api.contact_request(c)
        api.contact_body_a(cmd, body_a)
        api.contact_body_b(cmd, body_b)
        if api.status_type(api.submit(c, cmd)) != CMD_CONTACT_POINT_INFORMATION_COMPLETED:
            raise PhysicsError("cannot read the contact points")
        api.contact_info(c, out)
        return 0

    cdef void torques(self, int body, int j0, int j1, double f0, double f1) except *:
        """setJointMotorControlArray(TORQUE_CONTROL) on two joints."""
        cdef Handle c = self._live()
        cdef Handle cmd = api.joint_control(c, body, CONTROL_MODE_TORQUE)
        api.set_force_torque(cmd, self.u_index[j0], f0)
        api.set_force_torque(cmd, self.u_index[j1], f1)
        api.submit(c, cmd)

    cdef void position_targets(self, int body, int j0, int j1, double p0, double p1, double v0, double v1,
                               double force, double kp, double kd) except *:
        """setJointMotorControlArray(POSITION_CONTROL) on two joints, one force limit and gain pair for both."""
        cdef Handle c = self._live()
        cdef Handle cmd = api.joint_control(c, body, CONTROL_MODE_POSITION_VELOCITY_PD)
        api.set_position(cmd, self.q_index[j0], p0)
        api.set_kp(cmd, self.u_index[j0], kp)
        api.set_velocity(cmd, self.u_index[j0], v0)
        api.set_kd(cmd, self.u_index[j0], kd)
        api.set_max_force(cmd, self.u_index[j0], force)
        api.set_position(cmd, self.q_index[j1], p1)
        api.set_kp(cmd, self.u_index[j1], kp)
        api.set_velocity(cmd, self.u_index[j1], v1)
        api.set_kd(cmd, self.u_index[j1], kd)
        api.set_max_force(cmd, self.u_index[j1], force)
        api.submit(c, cmd)

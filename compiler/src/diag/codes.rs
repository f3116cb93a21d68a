//! The catalogue of diagnostic codes. A code is stable once released: never renumber one;
//! retire it and take a new number. Ranges: E00xx source text and tokens, E01xx syntax,
//! E02xx names and imports, E03xx types, E04xx uniform/varying, E05xx control flow, inlining
//! and unrolling, E06xx parameters, ranges and defaults, E07xx constant evaluation, E08xx
//! range and precision analysis, E09xx fitting the machine, E10xx scene files, their meshes and materials, E11xx the command line
//! and machine files, E12xx rendering, E13xx IR handed to a backend that breaks the IR's
//! invariants (a bug of whoever built it); W0xxx and W10xx warnings likewise.

use super::Severity;

macro_rules! codes {
    ($($name:ident = $text:literal, $sev:ident, $summary:literal;)*) => {
        /// A stable diagnostic code.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Code { $($name,)* }

        impl Code {
            pub const ALL: &'static [Code] = &[$(Code::$name,)*];

            /// The code as users see it, e.g. `E0101`.
            pub fn as_str(self) -> &'static str {
                match self { $(Code::$name => $text,)* }
            }

            pub fn severity(self) -> Severity {
                match self { $(Code::$name => Severity::$sev,)* }
            }

            /// One line saying what the code means (for docs and `--explain`).
            pub fn summary(self) -> &'static str {
                match self { $(Code::$name => $summary,)* }
            }
        }
    };
}

codes! {
    // Source text and tokens.
    NotUtf8 = "E0001", Error, "the source file is not valid UTF-8";
    UnknownCharacter = "E0002", Error, "a character that starts no token";
    UnterminatedComment = "E0003", Error, "a block comment that is never closed";
    IntegerTooLarge = "E0004", Error, "an integer literal too large to represent";
    MalformedNumber = "E0005", Error, "a number literal of a form the language does not have";
    UnterminatedString = "E0006", Error, "a string literal with no closing quote on its line";
    FloatTooLarge = "E0007", Error, "a float literal too large to represent";
    // Syntax.
    UnexpectedToken = "E0100", Error, "a token where the grammar expects something else";
    UnexpectedEnd = "E0101", Error, "the input ends before the construct is complete";
    UnclosedDelimiter = "E0102", Error, "an opening bracket, brace or parenthesis that is never closed";
    ChainedComparison = "E0103", Error, "comparisons do not chain";
    TooDeeplyNested = "E0104", Error, "an expression or block nested more deeply than the compiler allows";
    // Names and imports.
    UnknownName = "E0200", Error, "a name that is not defined";
    DuplicateDefinition = "E0201", Error, "two items or parameters with the same name";
    AmbiguousName = "E0202", Error, "a name that two visible items define";
    ShadowsBuiltin = "E0203", Error, "a user name that shadows a built-in input or function";
    ImportNotFound = "E0204", Error, "an imported file that cannot be read";
    ImportCycle = "E0205", Error, "files that import each other";
    UnknownFunction = "E0206", Error, "a call of a function that is not defined";
    AssignToImmutable = "E0207", Error, "an assignment to a `let`, a parameter, a constant or an input";
    UnknownSurface = "E0208", Error, "no surface of the requested name, or no surface at all";
    NotAValue = "E0209", Error, "a function or surface used as a value";
    // Types.
    TypeMismatch = "E0300", Error, "a value of one type where another is required";
    WrongArgumentCount = "E0301", Error, "a call with the wrong number of arguments";
    BadSwizzle = "E0302", Error, "a component or swizzle the value does not have";
    ConstructorSize = "E0303", Error, "a vector constructor whose arguments do not add up";
    BadOperands = "E0304", Error, "an operator applied to types it does not take";
    BadArgument = "E0305", Error, "a built-in called with arguments of types it does not take";
    NoScreenDerivative = "E0306", Error, "an `fwidth` of a value that has no screen-space derivatives";
    // Uniform and varying.
    VaryingInUniformPosition = "E0400", Error, "a per-pixel value where a uniform one is required";
    // Control flow, inlining, unrolling.
    MissingReturn = "E0500", Error, "a path through a function or surface that returns nothing";
    Recursion = "E0501", Error, "a function that calls itself, directly or not";
    UnrollLimit = "E0502", Error, "a loop whose unrolled size is past the limit";
    LoopBoundUnknown = "E0503", Error, "a loop bound that is neither constant nor a bounded uniform";
    NegativeExponent = "E0504", Error, "a `pow` exponent that is negative";
    // Parameters, ranges, defaults.
    EmptyRange = "E0600", Error, "a range whose lower end is above its upper end";
    OutOfRange = "E0601", Error, "a default or value outside its declared range";
    RangeOnWrongType = "E0602", Error, "a range declaration the parameter's type cannot have";
    MissingUniformValue = "E0603", Error, "a uniform with neither a default nor a value";
    BadParameter = "E0604", Error, "a parameter declaration the language does not allow";
    BadBinding = "E0605", Error, "a `--set` value that does not parse or fit the parameter";
    BadTexture = "E0606", Error, "a `--texture` that names no texture parameter, or an image that cannot be read or is not a power-of-two size";
    // Constant evaluation.
    NotConstant = "E0700", Error, "an expression that must be known at compile time but is not";
    ConstDivisionByZero = "E0701", Error, "an integer division by zero at compile time";
    ConstOverflow = "E0702", Error, "integer arithmetic at compile time that overflows";
    // Range and precision analysis.
    UnboundedRange = "E0800", Error, "a value whose range the compiler cannot bound";
    PrecisionUnreachable = "E0801", Error, "an output whose error bound cannot meet its target";
    // Fitting the machine.
    OutOfMemory = "E0900", Error, "a shader that needs more pixel memory than the machine has";
    TooWide = "E0901", Error, "a value wider than the machine can hold or deliver";
    NotOnMachine = "E0902", Error, "an operation the microcode backend cannot lower yet";
    // Scene files, meshes and materials.
    SceneUnreadable = "E1000", Error, "a scene file, mesh, shader or image that cannot be read";
    SceneSyntax = "E1001", Error, "a scene file that is not valid TOML";
    SceneUnknownKey = "E1002", Error, "a key the scene format does not have";
    SceneWrongType = "E1003", Error, "a scene value of the wrong type, or a required key left out";
    SceneNotFinite = "E1004", Error, "a scene or mesh number that is NaN or infinite";
    ObjectShape = "E1005", Error, "an object with no shape, or with more than one";
    UnknownMaterial = "E1006", Error, "an object naming a material the scene does not define";
    BadCamera = "E1007", Error, "a camera that defines no view: `look_at` at `position`, `up` along the view, or bad near and far planes";
    BadScreen = "E1008", Error, "a screen of zero size or larger than the limit";
    BadShapeValue = "E1009", Error, "a negative radius or size, a zero normal, or a non-positive `fit` or `scale`";
    MalformedMesh = "E1010", Error, "a mesh file line that is not Wavefront OBJ";
    MeshIndexOutOfRange = "E1011", Error, "a mesh face that refers to a vertex or texture coordinate the file does not have";
    EmptyMesh = "E1012", Error, "a mesh with no (non-degenerate) triangles";
    MaterialValueMissing = "E1020", Error, "a shader parameter that neither the material nor a default gives a value";
    UnknownMaterialParam = "E1021", Error, "a material value for a parameter its shader does not declare";
    MaterialWrongType = "E1022", Error, "a material value of a type the parameter does not have";
    MaterialOutOfRange = "E1023", Error, "a material value outside the parameter's declared range";
    BadMaterialImage = "E1024", Error, "a texture image that cannot be read or is not a power-of-two size";
    BadOverride = "E1025", Error, "a `--set` on a scene that names no material or parameter, or does not parse";
    GeometryParamType = "E1026", Error, "a varying the geometry supplies (`N`, `uv`) declared with another type, or `N` given a value by a material";

    // The command line and machine files.
    CannotAccessFile = "E1100", Error, "a file named on the command line that cannot be read, or an output that cannot be written";
    BadOption = "E1101", Error, "an option of the wrong form or outside its range, or one the command does not take";
    BadMachineFile = "E1102", Error, "a machine file that is not TOML, has an unknown field or a value the model cannot use";
    PastLimit = "E1103", Error, "an input larger than the command supports (a texture, a number of random pixels)";
    UnknownCode = "E1104", Error, "`--explain` of a code that does not exist";
    BadMicrocode = "E1105", Error, "an error in a hand-written microcode file (`ppsl asm`)";
    SweepMerge = "E1106", Error, "files given to `bench sweep --merge` that are not the slices of one sweep: not a sweep's JSON, another sweep's scene, machine, shaders or axes, a row twice or a row missing";

    // Rendering frames.
    BackendNotYet = "E1200", Error, "a rendering backend that is not built yet";
    CameraUnusable = "E1201", Error, "a camera or screen a frame cannot be made with";
    JitFailed = "E1202", Error, "a surface the JIT could not compile or run for a frame";
    ReserveTooLarge = "E1203", Error, "a `--reserve` (or a frame's own bits) that leaves a shading pass no memory";
    MachineMaterialRefused = "E1204", Error, "a material the machine cannot compile for a frame, on the machine less the frame's reserved bits";
    StoreBlockCollision = "E1205", Error, "a frame's saved G-buffer blocks or one pass's G-buffer blocks collide with another pass's backing-store blocks";
    GeometryPassFailed = "E1206", Error, "a region whose geometry pass the machine cannot make";
    MachineFrameFailed = "E1207", Error, "a frame's pass the simulator could not run (a bug of the frame, not of the scene)";
    GeometryFieldUnsupported = "E1210", Error, "a G-buffer field the machine's geometry pass cannot write (a perspective varying over too many bands, an interpolated `unit` one, a loaded `P` whose routine finds no room, a field kept in the backing store whose window finds no room below the frame's reserve, or vertex values outside the declared range)";
    GeometryPrimitiveUnsupported = "E1211", Error, "a primitive the machine's geometry pass cannot rasterize yet (a sphere across the near or far plane)";
    GeometryNumerics = "E1212", Error, "a primitive or machine whose numbers do not fit the QEE's word (the depth plane, an edge)";
    GeometrySphereDepth = "E1213", Error, "a sphere whose per-pixel fields the machine's geometry pass cannot make (the message says which): a `perspective` `uv` (its derivative numerators per pixel, not built) or another `perspective` field on it, an ellipsoid's normal (a normalize per pixel), a depth code whose range could leave the codes', or a per-pixel routine that does not fit the free bits";

    // IR handed to a backend.
    InvalidIr = "E1300", Error, "IR handed to a backend that breaks an IR invariant (a bug of whoever built it, not of the shader)";
    // Warnings.
    UnitDefaultNotUnit = "W0001", Warning, "a `unit` default or value whose length is more than 1 % from 1";
    UnreachableCode = "W0002", Warning, "statements after a `return` that can never run";
    UnusedVariable = "W0003", Warning, "a local that is never read";
    UnusedParameter = "W0004", Warning, "a parameter that the surface never reads";
    NoDerivatives = "W0005", Warning, "a `sample` whose coordinates have no derivatives: the finest level is used";
    IllConditioned = "W0800", Warning, "an operation whose precision degrades without limit near a point";
    PositionLoaded = "W0900", Warning, "`P` loaded by the geometry pass: derived from 32-bit slopes and `depth` it would miss the output's target";
    UnusedMaterial = "W1000", Warning, "a material that no object uses";
    DegenerateTriangles = "W1001", Warning, "a mesh with zero-area triangles, which were skipped";
}
